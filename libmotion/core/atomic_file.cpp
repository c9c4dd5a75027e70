#include "libmotion/core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "libmotion/core/error.h"

namespace motion::core {
namespace fs = std::filesystem;

namespace {
std::atomic<unsigned> g_counter{0};
}

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw IoError(path_, "empty output path");
  fs::path p(path_);
  fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw IoError(path_, "output folder does not exist");
  if (fs::is_directory(p, ec)) throw IoError(path_, "output path is a folder");
  if (access(dir.c_str(), W_OK) != 0) throw IoError(path_, "output folder is not writable");
  temp_ = (dir / ("." + p.filename().string() + ".tmp-" + std::to_string(getpid()) + "-" +
                  std::to_string(g_counter++)))
              .string();
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicOutput::commit() {
  int fd = ::open(temp_.c_str(), O_RDONLY);
  if (fd < 0) throw IoError(path_, "temporary output was not written");
  ::fsync(fd);
  ::close(fd);
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw IoError(path_, std::string("cannot rename temporary output: ") + std::strerror(errno));
  committed_ = true;
}

void write_file_atomic(const std::string& path, const std::function<void(std::ostream&)>& writer,
                       bool binary) {
  AtomicOutput out(path);
  {
    std::ofstream f(out.temp_path(), binary ? std::ios::binary | std::ios::trunc : std::ios::trunc);
    if (!f) throw IoError(path, "cannot create output file");
    writer(f);
    f.flush();
    if (!f) throw IoError(path, "write failed (disk full?)");
  }
  out.commit();
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "cannot open file");
  // Read straight into a string of the file's size: one copy of the text in memory, not the
  // two a stringstream holds (docs/limits.md). Streams without a size (pipes) fall back.
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && std::filesystem::is_regular_file(path, ec)) {
    std::string text(static_cast<size_t>(size), '\0');
    in.read(text.data(), static_cast<std::streamsize>(size));
    if (in.bad() || in.gcount() != static_cast<std::streamsize>(size)) throw IoError(path, "read failed");
    return text;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError(path, "read failed");
  return ss.str();
}

}  // namespace motion::core
