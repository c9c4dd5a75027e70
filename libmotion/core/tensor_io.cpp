#include "libmotion/core/tensor_io.h"

#include <torch/torch.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/line_reader.h"

namespace motion::core {

int64_t Table::column(const std::string& name, const std::string& file) const {
  for (size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int64_t>(i);
  throw ParseError(file, 1, "no column named '" + name + "'");
}

std::vector<std::string> default_columns(int64_t n, const std::string& prefix) {
  std::vector<std::string> out;
  for (int64_t i = 0; i < n; ++i) out.push_back(prefix + std::to_string(i));
  return out;
}

namespace {

std::string trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return std::string(s.substr(b, e - b));
}

std::string_view trim_view(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

}  // namespace

Table read_csv(const std::string& path, const CsvReadOptions& options) {
  // Streamed line by line: memory holds the values and one line, never the whole text
  // (a line is bounded by MOTION_MAX_LINE_BYTES, docs/limits.md).
  LineReader reader(path);
  Table t;
  int64_t line_no = 0;
  std::string buffer;
  std::string_view line;
  auto next_line = [&](std::string_view& out) {
    if (!reader.next(buffer)) return false;
    line_no = reader.line_number();
    out = buffer;
    return true;
  };
  // Header: first non-blank line.
  bool have_header = false;
  while (next_line(line)) {
    if (!trim_view(line).empty()) {
      have_header = true;
      break;
    }
  }
  if (!have_header) throw ParseError(path, 0, "empty CSV file (a header row is required)");
  {
    size_t b = 0;
    while (true) {
      size_t e = line.find(options.delimiter, b);
      std::string name = trim(line.substr(b, e == std::string_view::npos ? line.size() - b : e - b));
      if (name.empty())
        throw ParseError(path, line_no, "empty column name in header (column " +
                                            std::to_string(t.columns.size() + 1) + ")");
      t.columns.push_back(name);
      if (e == std::string_view::npos) break;
      b = e + 1;
    }
  }
  const size_t ncol = t.columns.size();
  std::vector<double> values;
  int64_t rows = 0;
  while (next_line(line)) {
    if (trim_view(line).empty()) continue;
    size_t b = 0;
    size_t col = 0;
    while (true) {
      size_t e = line.find(options.delimiter, b);
      std::string_view cell =
          trim_view(line.substr(b, e == std::string_view::npos ? line.size() - b : e - b));
      if (col >= ncol)
        throw ParseError(path, line_no, "row has more than the header's " + std::to_string(ncol) +
                                            " columns");
      if (cell.empty())
        throw ParseError(path, line_no, "empty cell in column '" + t.columns[col] + "'");
      double v = 0;
      const char* first = cell.data();
      if (*first == '+') ++first;
      auto res = std::from_chars(first, cell.data() + cell.size(), v);
      if (res.ec != std::errc() || res.ptr != cell.data() + cell.size()) {
        // from_chars handles "nan"/"inf"; anything else is non-numeric.
        throw ParseError(path, line_no, "non-numeric cell '" + std::string(cell) +
                                            "' in column '" + t.columns[col] + "'");
      }
      if (std::isnan(v) && !options.allow_nan)
        throw ParseError(path, line_no, "NaN in column '" + t.columns[col] + "'");
      values.push_back(v);
      ++col;
      if (e == std::string_view::npos) break;
      b = e + 1;
    }
    if (col != ncol)
      throw ParseError(path, line_no, "row has " + std::to_string(col) + " cells, header has " +
                                          std::to_string(ncol));
    ++rows;
  }
  t.data = torch::from_blob(values.data(), {rows, static_cast<int64_t>(ncol)}, torch::kFloat64)
               .clone();
  return t;
}

void write_csv(const std::string& path, const torch::Tensor& data,
               const std::vector<std::string>& columns, int precision) {
  torch::Tensor d = data;
  if (d.dim() == 1) d = d.unsqueeze(1);
  if (d.dim() != 2)
    throw ShapeError(path + ": write_csv expects a 1-D or 2-D tensor, got " +
                     std::to_string(d.dim()) + "-D");
  d = d.to(torch::kFloat64).contiguous();
  std::vector<std::string> names = columns.empty() ? default_columns(d.size(1)) : columns;
  if (static_cast<int64_t>(names.size()) != d.size(1))
    throw ShapeError(path + ": " + std::to_string(names.size()) + " column names for " +
                     std::to_string(d.size(1)) + " columns");
  write_file_atomic(path, [&](std::ostream& out) {
    for (size_t i = 0; i < names.size(); ++i) out << (i ? "," : "") << names[i];
    out << '\n';
    const double* p = d.data_ptr<double>();
    const int64_t r = d.size(0), c = d.size(1);
    char buf[64];
    std::string line;
    for (int64_t i = 0; i < r; ++i) {
      line.clear();
      for (int64_t j = 0; j < c; ++j) {
        if (j) line.push_back(',');
        auto res = std::to_chars(buf, buf + sizeof(buf), p[i * c + j], std::chars_format::general,
                                 precision);
        line.append(buf, res.ptr);
      }
      line.push_back('\n');
      out << line;
    }
  });
}

namespace {

struct NpyType {
  const char* descr;
  torch::ScalarType type;
  size_t size;
};

const NpyType kNpyTypes[] = {
    {"<f4", torch::kFloat32, 4}, {"<f8", torch::kFloat64, 8}, {"<i8", torch::kInt64, 8},
    {"<i4", torch::kInt32, 4},   {"|b1", torch::kBool, 1},    {"|u1", torch::kUInt8, 1},
};

}  // namespace

void write_npy(const std::string& path, const torch::Tensor& data) {
  torch::Tensor d = data.contiguous().cpu();
  const NpyType* nt = nullptr;
  for (const auto& t : kNpyTypes)
    if (t.type == d.scalar_type()) nt = &t;
  if (!nt) {
    d = d.to(torch::kFloat64);
    nt = &kNpyTypes[1];
  }
  std::string shape = "(";
  for (int64_t i = 0; i < d.dim(); ++i) shape += std::to_string(d.size(i)) + ",";
  if (d.dim() > 1) shape.pop_back();
  shape += ")";
  std::string header = std::string("{'descr': '") + nt->descr +
                       "', 'fortran_order': False, 'shape': " + shape + ", }";
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  write_file_atomic(
      path,
      [&](std::ostream& out) {
        out.write("\x93NUMPY\x01\x00", 8);
        const uint16_t len = static_cast<uint16_t>(header.size());
        const char lenb[2] = {static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
        out.write(lenb, 2);
        out.write(header.data(), static_cast<std::streamsize>(header.size()));
        out.write(static_cast<const char*>(d.data_ptr()),
                  static_cast<std::streamsize>(d.numel() * nt->size));
      },
      true);
}

namespace {

// The value text of `key` in a .npy header dict, e.g. "'<f8'" or "(3, 4)"; ParseError if absent.
std::string_view npy_field(std::string_view header, const std::string& key, const std::string& path) {
  const std::string quoted = "'" + key + "'";
  const size_t k = header.find(quoted);
  if (k == std::string_view::npos) throw ParseError(path, 0, ".npy header lacks '" + key + "'");
  size_t v = header.find(':', k + quoted.size());
  if (v == std::string_view::npos) throw ParseError(path, 0, ".npy header: no value for '" + key + "'");
  ++v;
  while (v < header.size() && header[v] == ' ') ++v;
  size_t e = v;
  if (v < header.size() && header[v] == '(') {
    e = header.find(')', v);
    if (e == std::string_view::npos) throw ParseError(path, 0, ".npy header: unclosed shape");
    ++e;
  } else if (v < header.size() && header[v] == '\'') {
    e = header.find('\'', v + 1);
    if (e == std::string_view::npos) throw ParseError(path, 0, ".npy header: unclosed string for '" + key + "'");
    ++e;
  } else {
    while (e < header.size() && header[e] != ',' && header[e] != '}') ++e;
  }
  return trim_view(header.substr(v, e - v));
}

}  // namespace

torch::Tensor read_npy(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "cannot open file");
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(path, ec);
  if (ec) throw IoError(path, "cannot read the file size: " + ec.message());
  char pre[12] = {0};
  in.read(pre, 10);
  if (in.gcount() < 10 || std::memcmp(pre, "\x93NUMPY", 6) != 0)
    throw ParseError(path, 0, "not a NumPy .npy file (bad magic)");
  const int major = static_cast<unsigned char>(pre[6]);
  uint64_t hlen = 0, hstart = 0;
  if (major == 1) {
    hlen = static_cast<unsigned char>(pre[8]) | (static_cast<unsigned char>(pre[9]) << 8);
    hstart = 10;
  } else if (major == 2 || major == 3) {
    in.read(pre + 10, 2);
    if (in.gcount() < 2) throw ParseError(path, 0, "truncated .npy header");
    for (int i = 0; i < 4; ++i) hlen |= static_cast<uint64_t>(static_cast<unsigned char>(pre[8 + i])) << (8 * i);
    hstart = 12;
  } else {
    throw ParseError(path, 0, "unsupported .npy version " + std::to_string(major));
  }
  // The header length is checked against the file before the header is read (numpy itself
  // writes headers of a few hundred bytes and refuses to read more than 10000 by default).
  constexpr uint64_t kMaxHeader = 1 << 16;
  if (hlen > kMaxHeader)
    throw ParseError(path, 0, ".npy header length " + std::to_string(hlen) + " exceeds the limit of " +
                                  std::to_string(kMaxHeader) + " bytes");
  if (file_size < hstart + hlen) throw ParseError(path, 0, "truncated .npy header");
  std::string header(hlen, '\0');
  in.read(header.data(), static_cast<std::streamsize>(hlen));
  if (static_cast<uint64_t>(in.gcount()) != hlen) throw ParseError(path, 0, "truncated .npy header");

  std::string_view descr = npy_field(header, "descr", path);
  if (descr.size() < 2 || descr.front() != '\'' || descr.back() != '\'')
    throw ParseError(path, 0, ".npy header: descr must be a quoted dtype, got '" + std::string(descr) + "'");
  descr = descr.substr(1, descr.size() - 2);
  const std::string_view fo = npy_field(header, "fortran_order", path);
  if (fo != "True" && fo != "False")
    throw ParseError(path, 0, ".npy header: fortran_order must be True or False, got '" + std::string(fo) + "'");
  const bool fortran = fo == "True";
  const std::string_view sh = npy_field(header, "shape", path);
  if (sh.size() < 2 || sh.front() != '(')
    throw ParseError(path, 0, ".npy header: shape must be a tuple, got '" + std::string(sh) + "'");
  const NpyType* nt = nullptr;
  for (const auto& t : kNpyTypes)
    if (descr == t.descr || (descr.size() == 3 && descr[0] == '=' && descr.substr(1) == std::string_view(t.descr).substr(1)))
      nt = &t;
  if (!nt) throw ParseError(path, 0, "unsupported .npy dtype '" + std::string(descr) + "'");
  // Dimensions: non-negative integers whose product, in bytes, the file must hold; checked
  // (without overflow) before the tensor is allocated, so a header claiming 10^15 values is an
  // error naming the bytes the file really has (docs/limits.md).
  const uint64_t data_start = hstart + hlen;
  const uint64_t available = file_size - data_start;
  std::vector<int64_t> shape;
  uint64_t n = 1;
  bool overflow = false, has_zero = false;
  {
    std::string_view body = sh.substr(1, sh.size() - 2);
    size_t b = 0;
    while (b <= body.size()) {
      size_t e = body.find(',', b);
      if (e == std::string_view::npos) e = body.size();
      std::string_view tok = trim_view(body.substr(b, e - b));
      if (!tok.empty()) {
        if (tok.back() == 'L') tok.remove_suffix(1);  // Python 2 longs
        int64_t d = -1;
        auto res = std::from_chars(tok.data(), tok.data() + tok.size(), d);
        if (res.ec != std::errc() || res.ptr != tok.data() + tok.size() || d < 0)
          throw ParseError(path, 0, ".npy header: bad dimension '" + std::string(tok) + "' in shape " + std::string(sh));
        if (shape.size() >= 64) throw ParseError(path, 0, ".npy header: more than 64 dimensions");
        shape.push_back(d);
        // n: the product of the non-zero dimensions (an empty array's is set to 0 below).
        if (d == 0) has_zero = true;
        else if (n > std::numeric_limits<uint64_t>::max() / static_cast<uint64_t>(d)) overflow = true;
        else n *= static_cast<uint64_t>(d);
      }
      b = e + 1;
    }
  }
  // LibTorch sizes a tensor in int64 over every non-zero dimension, even when another is 0 (an
  // empty array): a shape like (0, 2^32, 2^32) holds no value but cannot be allocated (found by
  // the npy harness, docs/fuzzing.md).
  if (n > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) overflow = true;
  if (has_zero) n = 0;
  if (overflow || n > available / nt->size)
    throw ParseError(path, 0, ".npy header declares shape " + std::string(sh) +
                                  (overflow ? std::string(" (its non-zero dimensions multiply to more than 2^63)")
                                            : " = " + std::to_string(n) + " values of " + std::to_string(nt->size) + " bytes") +
                                  ", more than the " + std::to_string(available) + " data bytes the file holds");
  std::vector<int64_t> tshape = shape;
  if (fortran) std::reverse(tshape.begin(), tshape.end());
  torch::Tensor t = torch::empty(tshape, torch::TensorOptions().dtype(nt->type));
  const auto bytes = static_cast<std::streamsize>(n * nt->size);
  in.read(static_cast<char*>(t.data_ptr()), bytes);
  if (in.gcount() != bytes) throw ParseError(path, 0, "truncated .npy data: expected " + std::to_string(n) + " values");
  if (nt->type == torch::kBool) {
    // Any byte but 0 and 1 is not a bool (and undefined behaviour to read as one).
    const auto* p = static_cast<const unsigned char*>(t.data_ptr());
    for (uint64_t i = 0; i < n; ++i)
      if (p[i] > 1) throw ParseError(path, 0, ".npy bool array holds the byte " + std::to_string(p[i]));
  }
  if (fortran && t.dim() > 1) {
    std::vector<int64_t> perm;
    for (int64_t i = t.dim() - 1; i >= 0; --i) perm.push_back(i);
    t = t.permute(perm).contiguous();
  }
  return t;
}

Table read_table(const std::string& path, const CsvReadOptions& options) {
  auto ends_with = [&](const char* ext) {
    const size_t n = std::strlen(ext);
    return path.size() >= n && path.compare(path.size() - n, n, ext) == 0;
  };
  if (ends_with(".npy")) {
    torch::Tensor t = read_npy(path).to(torch::kFloat64);
    if (t.dim() == 1) t = t.unsqueeze(1);
    if (t.dim() != 2) throw ParseError(path, 0, "expected a 1-D or 2-D array");
    if (!options.allow_nan && t.isnan().any().item<bool>())
      throw ParseError(path, 0, "array contains NaN");
    return Table{default_columns(t.size(1)), t};
  }
  if (ends_with(".csv") || ends_with(".txt")) return read_csv(path, options);
  throw IoError(path, "unknown table format (expected .csv or .npy)");
}

void write_table(const std::string& path, const torch::Tensor& data,
                 const std::vector<std::string>& columns) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".npy") == 0) {
    write_npy(path, data);
  } else if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0) {
    write_csv(path, data, columns);
  } else {
    throw IoError(path, "unknown table format (expected .csv or .npy)");
  }
}

}  // namespace motion::core
