#pragma once
// The start-up every chapter recipe shares: the command line (--config, --out, --set, --stage,
// --force, -v and --root), logging, the recipe YAML with the overrides applied and its top-level
// keys checked, the thread settings, and one error line with a non-zero exit status for any
// failure (core/exit_status.h).
//
// Data-parallel (docs/distributed.md): with --world-size N --rank R --master host:port, or under
// torchrun (its RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT), the process joins a group of N
// ranks (the recipe configuration, corpus roots aside, must agree) and every training stage
// (train::train_or_reuse) runs data-parallel over them. Every rank runs every stage (as with
// --force; --stage is refused), so that all make the same trainings in the same order and get
// the same inputs. Rank 0 alone writes the run folder; rank R > 0 works in a private temporary
// folder (its `out`), removed at exit. A recipe's main is
//
//   int main(int argc, char** argv) {
//     return recipes::run(argc, argv, kRecipe, [](recipes::Recipe& r) { ...stages...; return 0; });
//   }
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "recipes/common/stages.h"

namespace motion::recipes {

struct RecipeInfo {
  std::string name;         // the recipe's folder under recipes/, e.g. "ch3_head_waveform"
  std::string title;        // the --help line
  std::string config_file;  // default YAML in that folder, e.g. "ch3.yaml"
  std::string default_out;  // default run folder, e.g. "runs/ch3"
  std::string stage_help;   // what --stage accepts
  // --root PATH sets corpus.root; with named_roots, --root NAME=PATH (repeatable) sets
  // corpora.NAME.corpus.root (UsageError for a NAME not in corpora).
  std::string root_help;
  bool named_roots = false;
  std::vector<std::string> keys;  // the YAML's top-level keys (others: ConfigError)
};

struct Recipe {
  core::ConfigNode config;  // overrides applied, top-level keys checked, threads applied
  std::string config_path, out;
  std::set<std::string> only;  // --stage names
  bool force = false;
  int rank = 0, world_size = 1;  // this process's place in a data-parallel run
  // XXH3 of the whole configuration (the key of stages that depend on all of it).
  std::string config_key() const;
  // Creates the run folder `out` and writes out/config.yaml (call once the configuration is
  // validated), then returns the stage runner of `dir` (default: out).
  StageRunner open(const std::string& dir = "") const;
  StageRunner runner(const std::string& dir) const;  // a runner of a sub-folder, same selection
};

// Parses the command line, loads the configuration and runs `body`; returns the exit status:
// body's, 0 for --help, 2 for bad usage, 1 (with one error line) for any exception.
int run(int argc, char** argv, const RecipeInfo& info, const std::function<int(Recipe&)>& body);

}  // namespace motion::recipes
