#pragma once
// Reads a text file line by line in fixed-size blocks, so that memory stays bounded by the
// longest line and not by the file: a line longer than InputLimits::line_bytes
// (MOTION_MAX_LINE_BYTES, docs/limits.md) is a ParseError naming the file, the line and the
// limit, raised before more than the limit is held.
#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace motion::core {

class LineReader {
 public:
  // IoError naming the file if it cannot be opened. max_line_bytes <= 0: the limit in force.
  explicit LineReader(std::string path, int64_t max_line_bytes = 0);

  // The next line without its '\n' (a trailing '\r' is kept); false at the end of the file.
  bool next(std::string& line);
  // 1-based number of the line last returned (0 before the first).
  int64_t line_number() const { return line_; }
  const std::string& path() const { return path_; }

 private:
  bool fill();

  std::string path_;
  std::ifstream in_;
  int64_t max_;
  std::vector<char> buf_;
  size_t pos_ = 0, len_ = 0;
  int64_t line_ = 0;
};

}  // namespace motion::core
