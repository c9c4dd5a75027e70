#pragma once
// Writes a float64 .npy file byte by byte (NPY format 1.0: magic, header length, the header
// dict padded with spaces to a 64-byte boundary, then the little-endian values), so tests can
// lay down files in a fixed on-disk format without going through core::write_npy.
#include <cstdint>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace motion::test {

// shape "(3,)" or "(2, 3)"; values in C order.
inline void write_npy_f8_literal(const std::string& path, const std::string& shape,
                                 const std::vector<double>& values) {
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }";
  const size_t unpadded = 10 + header.size() + 1;  // magic(6) version(2) length(2) header '\n'
  header += std::string((64 - unpadded % 64) % 64, ' ') + "\n";
  std::ofstream o(path, std::ios::binary);
  o.write("\x93NUMPY\x01\x00", 8);
  const uint16_t n = static_cast<uint16_t>(header.size());
  const char len[2] = {static_cast<char>(n & 0xff), static_cast<char>(n >> 8)};
  o.write(len, 2);
  o << header;
  for (double v : values) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    for (int b = 0; b < 8; ++b) o.put(static_cast<char>((bits >> (8 * b)) & 0xff));
  }
  if (!o) throw std::runtime_error("cannot write " + path);
}

}  // namespace motion::test
