#include "recipes/common/stages.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"

namespace motion::recipes {
namespace fs = std::filesystem;

StageRunner::StageRunner(std::string run_dir, std::set<std::string> only, bool force)
    : run_dir_(std::move(run_dir)), only_(std::move(only)), force_(force) {
  std::error_code ec;
  fs::create_directories(fs::path(run_dir_) / "stages", ec);
  if (ec) throw IoError(run_dir_, "cannot create run folder: " + ec.message());
}

std::string StageRunner::marker(const std::string& name) const {
  return (fs::path(run_dir_) / "stages" / (name + ".json")).string();
}

std::string StageRunner::path(const std::string& relative) const {
  fs::path p = fs::path(run_dir_) / relative;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  return p.string();
}

bool StageRunner::done(const std::string& name, const std::string& key) const {
  std::ifstream in(marker(name));
  if (!in) return false;
  try {
    auto j = nlohmann::json::parse(in);
    return j.value("key", "") == key;
  } catch (const std::exception&) {
    return false;
  }
}

nlohmann::json StageRunner::run(const std::string& name, const std::string& key,
                                const std::function<nlohmann::json()>& fn) {
  bool selected = only_.empty() || only_.count(name);
  // A group name selects its members: "embedding" selects "embedding.A", "embedding.B", ...
  for (const auto& o : only_)
    selected = selected || (name.size() > o.size() && name.compare(0, o.size(), o) == 0 && name[o.size()] == '.');
  if (!(force_ && selected) && done(name, key)) {
    spdlog::info("stage {}: up to date, skipped", name);
    std::ifstream in(marker(name));
    return nlohmann::json::parse(in)["result"];
  }
  if (!selected)
    throw UsageError("stage '" + name + "' is needed but not done; run it (or all stages) first");
  spdlog::info("stage {}: running", name);
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json result = fn();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json m{{"stage", name}, {"key", key}, {"seconds", secs}, {"result", result}};
  core::write_file_atomic(marker(name), [&](std::ostream& out) { out << m.dump(2) << "\n"; });
  spdlog::info("stage {}: done in {:.1f} s", name, secs);
  executed_.push_back(name);
  return result;
}

std::string stage_key(const std::vector<std::string>& parts) {
  std::string acc;
  for (const auto& p : parts) acc = core::hash_combine(acc, p);
  return core::hash_bytes(acc);
}

}  // namespace motion::recipes
