#include "libmotion/core/line_reader.h"

#include <cstring>

#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"

namespace motion::core {

LineReader::LineReader(std::string path, int64_t max_line_bytes)
    : path_(std::move(path)),
      in_(path_, std::ios::binary),
      max_(max_line_bytes > 0 ? max_line_bytes : input_limits().line_bytes),
      buf_(1 << 16) {
  if (!in_) throw IoError(path_, "cannot open file");
}

bool LineReader::fill() {
  in_.read(buf_.data(), static_cast<std::streamsize>(buf_.size()));
  if (in_.bad()) throw IoError(path_, "read failed");
  pos_ = 0;
  len_ = static_cast<size_t>(in_.gcount());
  return len_ > 0;
}

bool LineReader::next(std::string& line) {
  line.clear();
  bool any = false;
  while (true) {
    if (pos_ == len_ && !fill()) {
      if (!any) return false;
      break;  // last line without '\n'
    }
    any = true;
    const char* b = buf_.data() + pos_;
    const char* nl = static_cast<const char*>(std::memchr(b, '\n', len_ - pos_));
    const size_t take = nl ? static_cast<size_t>(nl - b) : len_ - pos_;
    if (static_cast<int64_t>(line.size() + take) > max_)
      throw ParseError(path_, line_ + 1,
                       "line longer than the limit of " + std::to_string(max_) +
                           " bytes (set MOTION_MAX_LINE_BYTES to allow more)");
    line.append(b, take);
    pos_ += take;
    if (nl) {
      ++pos_;
      break;
    }
  }
  ++line_;
  return true;
}

}  // namespace motion::core
