#include "libmotion/core/threads.h"

#include <torch/torch.h>

#include <cstdlib>
#include <fstream>
#include <string>

namespace motion::core {

const std::vector<std::pair<std::string, int>>& network_thread_defaults() {
  // docs/performance.md, "Threads" (bench/results/2026-12-18-train-3rounds-malloc.log, wall
  // per step at 1 / 2 intra-op threads, median of 3 rounds): one intra-op thread with OpenBLAS's
  // own threads on the second core is faster for every network (FNN M 151 / 245 ms, MR 631 /
  // 701) but the double DCCCAE (6 740 / 5 532 ms), which gets 2.
  static const std::vector<std::pair<std::string, int>> table{
      {"cccae", 1}, {"regressor_m", 1}, {"regressor_mr", 1}, {"regressor_mr2", 1},
      {"postfilter", 1}, {"frame_to_sequence", 1}, {"double_dcccae", 2}};
  return table;
}

int network_intra_op_default(const std::string& kind) {
  for (const auto& [name, threads] : network_thread_defaults())
    if (name == kind || (kind == "regressor" && name.rfind("regressor_", 0) == 0)) return threads;
  return 1;
}

ThreadConfig ThreadConfig::from_config(const ConfigNode& node) {
  ThreadConfig c;
  node.check_keys({"intra_op", "inter_op"});
  node.get("intra_op", c.intra_op);
  node.get("inter_op", c.inter_op);
  if (c.intra_op < 1) node.fail("intra_op", "must be >= 1");
  if (c.inter_op < 1) node.fail("inter_op", "must be >= 1");
  return c;
}

ThreadConfig ThreadConfig::from_env(ThreadConfig base) {
  auto read = [](const char* name, int& v) {
    if (const char* s = std::getenv(name)) {
      try {
        v = std::stoi(s);
      } catch (const std::exception&) {
        throw ConfigError("<environment>", 0, name, std::string("expected an integer, got '") + s + "'");
      }
    }
  };
  read("MOTION_INTRA_OP_THREADS", base.intra_op);
  read("MOTION_INTER_OP_THREADS", base.inter_op);
  base.validate();
  return base;
}

void ThreadConfig::validate() const {
  if (intra_op < 1) throw ConfigError("", 0, "threads.intra_op", "must be >= 1");
  if (inter_op < 1) throw ConfigError("", 0, "threads.inter_op", "must be >= 1");
}

void ThreadConfig::apply() const {
  validate();
  torch::set_num_threads(intra_op);
  // The inter-op pool can only be sized once, before it starts; later calls are ignored.
  static bool inter_set = false;
  if (!inter_set) {
    try {
      torch::set_num_interop_threads(inter_op);
    } catch (const c10::Error&) {
    }
    inter_set = true;
  }
}

std::string ThreadConfig::to_string() const {
  return "intra_op=" + std::to_string(intra_op) + " inter_op=" + std::to_string(inter_op);
}

std::string loaded_blas_path() {
  std::ifstream maps("/proc/self/maps");
  std::string line, found;
  while (std::getline(maps, line)) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    const auto base = path.substr(path.rfind('/') + 1);
    if (base.rfind("libopenblas", 0) == 0 || base.rfind("libblas", 0) == 0 ||
        base.rfind("libmkl_rt", 0) == 0 || base.rfind("libblis", 0) == 0) {
      // Prefer an OpenBLAS mapping when several BLAS libraries are present.
      if (found.empty() || path.find("openblas") != std::string::npos) found = path;
    }
  }
  return found.empty() ? "unknown" : found;
}

std::string loaded_blas_name() {
  const std::string p = loaded_blas_path();
  if (p.find("openblas-pthread") != std::string::npos) return "openblas-pthread";
  if (p.find("openblas-openmp") != std::string::npos) return "openblas-openmp";
  if (p.find("openblas") != std::string::npos) return "openblas";
  if (p.find("mkl") != std::string::npos) return "mkl";
  if (p.find("blis") != std::string::npos) return "blis";
  if (p.find("/blas/") != std::string::npos) return "reference";
  return "unknown";
}

}  // namespace motion::core
