#include "libmotion/core/threads.h"

#include "libmotion/core/allocator.h"

#include <torch/torch.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>

namespace motion::core {

namespace {
std::atomic<int> g_optimizer_threads{ThreadConfig::default_optimizer_threads()};
std::atomic<int> g_elementwise_threads{ThreadConfig::default_optimizer_threads()};
}  // namespace

void set_optimizer_threads(int threads) { g_optimizer_threads = std::max(1, threads); }
int optimizer_threads() { return g_optimizer_threads; }
void set_elementwise_threads(int threads) { g_elementwise_threads = std::max(1, threads); }
int elementwise_threads() { return g_elementwise_threads; }

int ThreadConfig::default_optimizer_threads() {
  return std::thread::hardware_concurrency() >= 2 ? 2 : 1;
}

ThreadConfig ThreadConfig::from_config(const ConfigNode& node) {
  ThreadConfig c;
  node.check_keys({"intra_op", "inter_op", "optimizer", "elementwise"});
  node.get("intra_op", c.intra_op);
  node.get("inter_op", c.inter_op);
  node.get("optimizer", c.optimizer);
  node.get("elementwise", c.elementwise);
  if (c.intra_op < 1) node.fail("intra_op", "must be >= 1");
  if (c.inter_op < 1) node.fail("inter_op", "must be >= 1");
  if (c.optimizer < 1) node.fail("optimizer", "must be >= 1");
  if (c.elementwise < 1) node.fail("elementwise", "must be >= 1");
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
  read("MOTION_OPTIMIZER_THREADS", base.optimizer);
  read("MOTION_ELEMENTWISE_THREADS", base.elementwise);
  base.validate();
  return base;
}

void ThreadConfig::validate() const {
  if (intra_op < 1) throw ConfigError("", 0, "threads.intra_op", "must be >= 1");
  if (inter_op < 1) throw ConfigError("", 0, "threads.inter_op", "must be >= 1");
  if (optimizer < 1) throw ConfigError("", 0, "threads.optimizer", "must be >= 1");
  if (elementwise < 1) throw ConfigError("", 0, "threads.elementwise", "must be >= 1");
}

void ThreadConfig::apply() const {
  validate();
  // Once per process, from the environment (allocator.h): the processes that set up threads
  // are the ones that train and synthesise.
  static const bool allocator_set = (install_caching_allocator(), true);
  (void)allocator_set;
  torch::set_num_threads(intra_op);
  set_optimizer_threads(optimizer);
  set_elementwise_threads(elementwise);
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
  return "intra_op=" + std::to_string(intra_op) + " inter_op=" + std::to_string(inter_op) +
         " optimizer=" + std::to_string(optimizer) + " elementwise=" + std::to_string(elementwise);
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
