#include "recipes/common/start.h"

#include <CLI/CLI.hpp>

#include <filesystem>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/exit_status.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/threads.h"
#include "recipes/common/models.h"

namespace motion::recipes {
namespace fs = std::filesystem;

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
  try {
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
    core::ThreadConfig::from_config(r.config.child("threads")).apply();
    return body(r);
  } catch (...) {
    return core::report_current_exception();
  }
}

}  // namespace motion::recipes
