#include "recipes/common/corpus.h"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <system_error>

#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"
#include "libmotion/data/synth/corpus.h"

namespace motion::recipes {
namespace fs = std::filesystem;

namespace {

data::synth::CorpusOptions synthetic_options(const CorpusSpec& spec) {
  data::synth::CorpusOptions o;
  o.layout = data::synth::parse_layout(spec.layout);
  o.subjects = spec.subjects;
  o.recordings = spec.recordings;
  o.minutes = spec.minutes;
  o.seed = spec.seed;
  return o;
}

}  // namespace

CorpusSpec CorpusSpec::from_config(const core::ConfigNode& node) {
  CorpusSpec c;
  node.check_keys({"layout", "root", "synthetic"});
  node.get("layout", c.layout);
  node.get("root", c.root);
  const auto syn = node.child("synthetic");
  syn.check_keys({"subjects", "recordings", "minutes", "seed"});
  syn.get("subjects", c.subjects);
  syn.get("recordings", c.recordings);
  syn.get("minutes", c.minutes);
  syn.get("seed", c.seed);
  if (c.layout != "uoe" && c.layout != "iemocap" && c.layout != "trinity")
    node.fail("layout", "unknown layout '" + c.layout + "' (expected uoe, iemocap or trinity)");
  std::error_code ec;  // a name the system refuses (too long, no access) is not a folder either
  if (!c.root.empty() && !fs::is_directory(c.root, ec))
    node.fail("root", "corpus root '" + c.root + "' is not a folder");
  if (c.root.empty()) {
    // The synthetic corpus's sizes, checked here rather than when its first stage runs.
    try {
      synthetic_options(c).validate();
    } catch (const UsageError& e) {
      // CorpusOptions names its command-line flag ("--minutes: ..."): located at the key instead.
      const std::string m = e.what();
      const auto colon = m.find(": ");
      if (m.rfind("--", 0) == 0 && colon != std::string::npos)
        syn.fail(m.substr(2, colon - 2), m.substr(colon + 2));
      syn.fail("", m);
    }
  }
  return c;
}

std::string CorpusSpec::key() const {
  if (!root.empty()) return "root:" + fs::absolute(root).string();
  return "synthetic:" + layout + ":" + std::to_string(subjects) + ":" + std::to_string(recordings) +
         ":" + std::to_string(minutes) + ":" + std::to_string(seed);
}

std::string prepare_corpus(const CorpusSpec& spec, const std::string& run_dir) {
  if (!spec.root.empty()) return spec.root;
  const std::string root = (fs::path(run_dir) / "corpus").string();
  const data::synth::CorpusOptions o = synthetic_options(spec);
  o.validate();
  const auto summary = data::synth::write_corpus(root, o);
  spdlog::info("synthetic {} corpus: {} recordings, {:.1f} min, in {}", spec.layout,
               summary.recordings, summary.seconds / 60, root);
  return root;
}

}  // namespace motion::recipes
