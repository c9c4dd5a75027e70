#pragma once
// Every test writes under its own temporary folder, through this header alone: a ScratchDir is a
// fresh folder under the system's temporary folder ($TMPDIR), named by the test and the process
// id (two builds testing at once never share one), removed when the object goes out of scope.
// scratch_path() and fresh_dir() place files and folders in the test program's own ScratchDir,
// which lives until the program ends.
#include <unistd.h>

#include <filesystem>
#include <string>

namespace motion::testing {

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name)
      : path_(std::filesystem::temp_directory_path() / ("motion_" + name + "_" + std::to_string(::getpid()))),
        owner_(::getpid()) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    if (::getpid() != owner_) return;  // a forked child leaves its parent's folder alone
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string str(const std::string& child = "") const { return child.empty() ? path_.string() : (path_ / child).string(); }

 private:
  std::filesystem::path path_;
  pid_t owner_;
};

// The test program's own folder, made on first use.
inline const ScratchDir& program_scratch() {
  static const ScratchDir dir("test");
  return dir;
}

// `name` (a file or folder name, possibly with sub folders) in the program's folder; its parent
// folder exists, the path itself is left as it is.
inline std::filesystem::path scratch_path(const std::string& name) {
  const auto p = program_scratch().path() / name;
  std::filesystem::create_directories(p.parent_path());
  return p;
}

// A fresh, empty folder `name` in the program's folder.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto p = scratch_path(name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace motion::testing
