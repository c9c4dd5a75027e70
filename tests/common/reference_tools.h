#pragma once
// Reference tools a test compares against (numpy, python3-torch, sptk, ...). scripts/setup.sh
// installs all of them, so a missing one fails the test. MOTION_ALLOW_SKIP=1 turns that into a
// skip: the test case returns early with a warning and the test executable exits with 77,
// which CTest (SKIP_RETURN_CODE 77) shows as "skipped", never as "passed".
#include <catch2/catch.hpp>

#include <cstdlib>
#include <string>

namespace motion::test {

// Set by skip_missing(); read by tests/catch_main.cpp to choose the exit status.
bool& any_skipped();

inline bool skips_allowed() {
  const char* v = std::getenv("MOTION_ALLOW_SKIP");
  return v && std::string(v) == "1";
}

// True when `available`. Otherwise fails the current test case, or, with MOTION_ALLOW_SKIP=1,
// warns, marks the run skipped and returns false (the caller returns).
inline bool require_tool(bool available, const std::string& what) {
  if (available) return true;
  if (!skips_allowed())
    FAIL(what << " is not available (scripts/setup.sh installs it; MOTION_ALLOW_SKIP=1 skips)");
  WARN("skipped: " << what << " is not available (MOTION_ALLOW_SKIP=1)");
  any_skipped() = true;
  return false;
}

// Whether `python` can import every module in `modules` (space-separated, e.g. "numpy torch").
inline bool python_has(const std::string& python, const std::string& modules) {
  std::string imports;
  for (size_t i = 0; i < modules.size();) {
    const size_t j = modules.find(' ', i);
    const std::string m = modules.substr(i, j == std::string::npos ? std::string::npos : j - i);
    if (!m.empty()) imports += "import " + m + "; ";
    if (j == std::string::npos) break;
    i = j + 1;
  }
  return std::system((python + " -c '" + imports + "' >/dev/null 2>&1").c_str()) == 0;
}

}  // namespace motion::test
