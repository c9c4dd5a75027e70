#include "recipes/common/start.h"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <filesystem>
#include <memory>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/exit_status.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/threads.h"
#include "libmotion/cpu/malloc_tuning.h"
#include "libmotion/dist/process_group.h"
#include "libmotion/train/train_or_reuse.h"
#include "recipes/common/models.h"

namespace motion::recipes {
namespace fs = std::filesystem;

namespace {

void remove_roots(YAML::Node node) {
  if (node.IsMap()) {
    node.remove("root");
    for (auto it : node) remove_roots(it.second);
  } else if (node.IsSequence()) {
    for (auto it : node) remove_roots(it);
  }
}

// What every rank of a data-parallel run must agree on: the recipe and its configuration without
// the corpus roots (`root` keys: the paths may differ between machines). The data itself is
// compared at each training (train_or_reuse's training keys).
std::string recipe_fingerprint(const std::string& name, const core::ConfigNode& config) {
  YAML::Node copy = YAML::Clone(config.raw());
  remove_roots(copy);
  YAML::Emitter e;
  e << copy;
  return core::hash_bytes(name + "\n" + e.c_str());
}

// Leaves the data-parallel state as a one-process run has it, and removes a rank's private run
// folder.
struct DistTeardown {
  std::string private_out;
  ~DistTeardown() {
    train::set_process_group(nullptr);
    std::error_code ec;
    if (!private_out.empty()) fs::remove_all(private_out, ec);
  }
};

}  // namespace

std::string Recipe::config_key() const { return core::hash_bytes(config.dump()); }

StageRunner Recipe::open(const std::string& dir) const {
  fs::create_directories(out);
  core::write_file_atomic(out + "/config.yaml", [&](std::ostream& o) { o << config.dump() << "\n"; });
  return runner(dir.empty() ? out : dir);
}

StageRunner Recipe::runner(const std::string& dir) const { return StageRunner(dir, only, force); }

int run(int argc, char** argv, const RecipeInfo& info, const std::function<int(Recipe&)>& body) {
  CLI::App app{info.title};
  Recipe r;
  r.config_path = data_root() + "/recipes/" + info.name + "/" + info.config_file;
  r.out = info.default_out;
  std::vector<std::string> sets, stages, roots;
  bool verbose = false;
  app.add_option("--config", r.config_path, "Recipe YAML (default: " + info.config_file + " beside the recipe)");
  app.add_option("--out", r.out, "Run folder (created; reruns skip finished stages)");
  app.add_option("--set", sets, "Override a config key: key.path=value (repeatable)");
  app.add_option("--stage", stages, info.stage_help);
  app.add_flag("--force", r.force, "Rerun the selected stages even when up to date");
  app.add_flag("-v,--verbose", verbose, "Debug logging");
  int world_size = 0, rank = 0;
  std::string master;
  double timeout = 60;
  app.add_option("--world-size", world_size,
                 "Processes of a data-parallel run (default: WORLD_SIZE, else 1)")
      ->check(CLI::PositiveNumber);
  app.add_option("--rank", rank, "This process's rank, 0..world-size-1 (with --world-size)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--master", master,
                 "host:port of rank 0's rendezvous store (with --world-size; default 127.0.0.1:29500)");
  app.add_option("--dist-timeout", timeout,
                 "Seconds a rank waits at rendezvous or for a peer before it stops with an error")
      ->check(CLI::PositiveNumber);
  if (info.named_roots)
    app.add_option("--root", roots, info.root_help);
  else
    app.add_option("--root", roots, info.root_help)->expected(1);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  core::init_logging(verbose ? core::Verbosity::kVerbose : core::Verbosity::kNormal);
  r.only.insert(stages.begin(), stages.end());
  DistTeardown teardown;
  try {
    dist::GroupOptions group;
    if (world_size > 0) {
      group.world_size = world_size;
      group.rank = rank;
      if (!master.empty()) group.set_master(master);
    } else {
      if (rank != 0 || !master.empty()) throw UsageError("--rank and --master need --world-size");
      group = dist::GroupOptions::from_env();
    }
    group.timeout_seconds = timeout;
    group.validate();
    r.config = core::ConfigNode::load_file(r.config_path);
    for (const auto& s : sets) r.config.apply_override(s);
    for (const auto& root : roots) {
      if (!info.named_roots) {
        if (!root.empty()) r.config.apply_override("corpus.root=" + root);
        continue;
      }
      const auto eq = root.find('=');
      if (eq == std::string::npos || eq == 0)
        throw UsageError("--root '" + root + "': expected NAME=PATH (e.g. uoe=/data/uoe)");
      if (!r.config.child("corpora").has(root.substr(0, eq)))
        throw UsageError("--root '" + root + "': no corpus '" + root.substr(0, eq) + "' in corpora of " +
                         r.config_path);
      r.config.apply_override("corpora." + root.substr(0, eq) + ".corpus.root=" + root.substr(eq + 1));
    }
    r.config.check_keys(info.keys);
    cpu::tune_malloc();  // LibTorch's large tensors stay in glibc's heap (cpu/malloc_tuning.h)
    core::ThreadConfig::from_config(r.config.child("threads")).apply();
    if (group.distributed()) {
      if (!r.only.empty())
        throw UsageError("--stage: a data-parallel run runs every stage on every rank "
                         "(docs/distributed.md)");
      r.force = true;
      r.rank = group.rank;
      r.world_size = group.world_size;
      if (r.rank > 0) {
        r.out = (fs::temp_directory_path() / ("motion_" + info.name + "_rank" +
                                              std::to_string(r.rank) + "_" + std::to_string(::getpid())))
                    .string();
        teardown.private_out = r.out;
      }
      train::set_process_group(std::make_shared<dist::ProcessGroup>(
          group, recipe_fingerprint(info.name, r.config), "recipe configuration"));
    }
    return body(r);
  } catch (...) {
    return core::report_current_exception();
  }
}

}  // namespace motion::recipes
