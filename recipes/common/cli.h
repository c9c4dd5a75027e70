#pragma once
// The command line every chapter recipe shares: --config, --out, --set, --stage, --force and
// -v (each recipe adds its own --root), parsing with the CLI's exit statuses, logging, and the
// recipe YAML with the --set overrides applied.
#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/core/logging.h"

namespace motion::recipes {

struct RecipeCommandLine {
  std::string config_path, out;
  std::vector<std::string> sets, stages;
  bool force = false, verbose = false;

  // config_path and out hold the defaults; `config_name` names the default file in the help.
  void add_to(CLI::App& app, const std::string& config_name, const std::string& stage_help) {
    app.add_option("--config", config_path, "Recipe YAML (default: " + config_name + " beside the recipe)");
    app.add_option("--out", out, "Run folder (created; reruns skip finished stages)");
    app.add_option("--set", sets, "Override a config key: key.path=value (repeatable)");
    app.add_option("--stage", stages, stage_help);
    app.add_flag("--force", force, "Rerun the selected stages even when up to date");
    app.add_flag("-v,--verbose", verbose, "Debug logging");
  }

  // Parses argv and starts logging; on a parse error (or --help) returns the exit status:
  // 0 for help, 2 for bad usage.
  std::optional<int> parse(CLI::App& app, int argc, char** argv) const {
    try {
      app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      return app.exit(e) == 0 ? 0 : 2;
    }
    core::init_logging(verbose ? core::Verbosity::kVerbose : core::Verbosity::kNormal);
    return std::nullopt;
  }

  // The recipe YAML with every --set override applied (ConfigError naming file and key).
  core::ConfigNode load_config() const {
    auto cfg = core::ConfigNode::load_file(config_path);
    for (const auto& s : sets) cfg.apply_override(s);
    return cfg;
  }
};

}  // namespace motion::recipes
