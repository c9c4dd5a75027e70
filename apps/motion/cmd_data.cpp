// `motion data summary --layout uoe|iemocap|trinity --root DIR`: what a researcher runs first on
// a new corpus. Prints JSON with the subjects and, per recording, duration, frames, fps,
// speaking and missing-data ratios (docs/corpora.md).
#include <torch/torch.h>

#include "command.h"
#include "libmotion/core/config.h"
#include "libmotion/data/corpus.h"

namespace {

struct Opts {
  std::string layout;
  std::string root;
  std::string config;
  double fps = 0;
  bool skip_incomplete = false;
  bool skip_unreadable = false;
};

motion::app::Registrar reg(
    "data", "Corpus tools: `data summary` describes a corpus as JSON", [](CLI::App& sub) {
      sub.require_subcommand(1);
      auto opts = std::make_shared<Opts>();
      CLI::App* s = sub.add_subcommand("summary", "Subjects and per-recording durations, frames, "
                                                  "speaking and missing-data ratios as JSON");
      s->add_option("--layout", opts->layout, "Corpus layout: uoe, iemocap or trinity")->required();
      s->add_option("--root", opts->root, "Corpus root folder")->required();
      s->add_option("--config", opts->config,
                    "YAML with loader settings (fps, gaps, speaking, joints, ...; docs/corpora.md)");
      s->add_option("--fps", opts->fps, "Motion frame rate (default: 100, Trinity 20)");
      s->add_flag("--skip-incomplete", opts->skip_incomplete,
                  "Skip recordings with a missing file (listed under \"skipped\") instead of failing");
      s->add_flag("--skip-unreadable", opts->skip_unreadable,
                  "Skip recordings that do not load (a file that does not parse, lengths that "
                  "disagree; listed under \"skipped\") instead of failing");
      return motion::app::Runner([opts]() {
        using namespace motion::data;
        const Layout layout = layout_from_string(opts->layout);
        LoadConfig cfg;
        if (!opts->config.empty())
          cfg = LoadConfig::from_config(motion::core::ConfigNode::load_file(opts->config));
        if (opts->fps > 0) cfg.fps = opts->fps;
        cfg.compute_features = false;
        ScanOptions so;
        so.skip_incomplete = opts->skip_incomplete;
        so.skip_unreadable = opts->skip_unreadable;
        Corpus c = load_corpus(layout, opts->root, cfg, so);
        nlohmann::json j;
        j["layout"] = to_string(layout);
        j["root"] = opts->root;
        j["subjects"] = c.scan.subjects;
        j["recordings"] = nlohmann::json::array();
        double total = 0;
        for (const auto& r : c.recordings) {
          const double T = static_cast<double>(r.frames());
          total += r.duration();
          j["recordings"].push_back({
              {"subject", r.subject},
              {"id", r.id},
              {"duration_s", r.duration()},
              {"frames", r.frames()},
              {"fps", r.fps},
              {"speaking_ratio", T > 0 ? r.speaking.sum().item<double>() / T : 0.0},
              {"missing_ratio", r.gaps.missing_ratio()},
              {"masked_ratio", T > 0 ? 1.0 - r.valid.sum().item<double>() / T : 0.0},
              {"trimmed_s", r.trimmed_s},
          });
        }
        j["total_duration_s"] = total;
        j["gaps"] = {{"gaps", c.gaps.gaps},
                     {"missing_frames", c.gaps.missing_frames},
                     {"filled_frames", c.gaps.filled_frames},
                     {"masked_frames", c.gaps.masked_frames},
                     {"before_start_frames", c.gaps.before_start_frames}};
        j["skipped_count"] = c.scan.skipped.size();
        j["skipped"] = nlohmann::json::array();
        for (const auto& [file, reason] : c.scan.skipped)
          j["skipped"].push_back({{"file", file}, {"reason", reason}});
        motion::app::print_json(j);
        return 0;
      });
    });

}  // namespace
