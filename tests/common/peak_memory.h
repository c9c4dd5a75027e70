#pragma once
// Peak resident memory of a call, for the input-limit tests (docs/limits.md): the kernel's
// high-water mark (VmHWM) is reset to the current resident size through /proc/self/clear_refs
// ("5", Linux >= 4.0), the call runs, and the growth of VmHWM over the resident size before it
// is what the call held at its peak. The tests' own start-up footprint (about 170 MB with
// LibTorch loaded) is thus not counted.
#include <cstdint>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>

namespace motion::test {

// "VmRSS" or "VmHWM" of /proc/self/status, in bytes.
inline int64_t proc_status_bytes(const std::string& field) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(field + ":", 0) == 0) return std::stoll(line.substr(field.size() + 1)) * 1024;
  throw std::runtime_error("/proc/self/status has no " + field);
}

// Bytes by which the peak resident size grew while `fn` ran.
inline int64_t peak_growth(const std::function<void()>& fn) {
  {
    std::ofstream reset("/proc/self/clear_refs");
    reset << "5";
    if (!reset.flush()) throw std::runtime_error("cannot reset the peak RSS (/proc/self/clear_refs)");
  }
  const int64_t before = proc_status_bytes("VmRSS");
  if (proc_status_bytes("VmHWM") > before + (4 << 20))
    throw std::runtime_error("the peak RSS was not reset by /proc/self/clear_refs");
  fn();
  return proc_status_bytes("VmHWM") - before;
}

}  // namespace motion::test
