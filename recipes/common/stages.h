#pragma once
// Staged, resumable recipe execution. A recipe is a sequence of named stages; each stage has a
// key (a content hash of its inputs and of its configuration). A stage whose marker file
// `RUN/stages/<name>.json` holds the same key is skipped and its recorded result reused; a stage
// that fails or is interrupted leaves no marker, so the next run redoes it. Stages write their
// outputs atomically, then the marker last.
#include <nlohmann/json.hpp>

#include <functional>
#include <set>
#include <string>
#include <vector>

namespace motion::recipes {

class StageRunner {
 public:
  // only: stage names to run (empty = all); a name also selects the stages it prefixes up to a
  // '.' ("regression" selects "regression.A" and "regression.A.MR"). Others are skipped if
  // done, else an error when a later stage needs them. force: rerun even when the key matches.
  StageRunner(std::string run_dir, std::set<std::string> only = {}, bool force = false);

  // Runs `fn` for stage `name` unless done with the same key. Returns the stage's result (the
  // JSON `fn` returned, or the recorded one).
  nlohmann::json run(const std::string& name, const std::string& key,
                     const std::function<nlohmann::json()>& fn);

  bool done(const std::string& name, const std::string& key) const;
  const std::string& run_dir() const { return run_dir_; }
  std::string path(const std::string& relative) const;  // RUN/relative (folders created)
  // Names of the stages that ran (not skipped) in this process, in order.
  const std::vector<std::string>& executed() const { return executed_; }

 private:
  std::string marker(const std::string& name) const;
  std::string run_dir_;
  std::set<std::string> only_;
  bool force_;
  std::vector<std::string> executed_;
};

// A key from parts (strings, e.g. file hashes and config dumps), order-sensitive.
std::string stage_key(const std::vector<std::string>& parts);

}  // namespace motion::recipes
