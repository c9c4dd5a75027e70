#pragma once
// The folder a harness writes its input file into: one per process under $TMPDIR, removed
// at exit (libFuzzer's -jobs/-workers each get their own).
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace motion::fuzz {

inline const std::string& scratch_dir() {
  struct Dir {
    std::string path;
    Dir() {
      path = (std::filesystem::temp_directory_path() / ("motion_fuzz_" + std::to_string(::getpid()))).string();
      std::filesystem::create_directories(path);
    }
    ~Dir() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Dir dir;
  return dir.path;
}

}  // namespace motion::fuzz
