// `motion datagen`: writes a synthetic corpus in the UoE, IEMOCAP or Trinity layout
// (libmotion/data/synth/corpus.h, docs/synthetic_corpora.md).
#include <ATen/Parallel.h>

#include <chrono>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/data/synth/corpus.h"

namespace {

struct Opts {
  std::string layout;
  std::string out;
  int64_t subjects = -1;
  int64_t recordings = 2;
  double minutes = 1.0;
  uint64_t seed = 1;
  double sample_rate = 0;
  bool truth = false;
  int jobs = 1;
};

motion::app::Registrar reg(
    "datagen", "Write a synthetic corpus (uoe, iemocap or trinity layout)",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Opts>();
      sub.add_option("--layout", o->layout, "uoe, iemocap or trinity")->required();
      sub.add_option("--out", o->out, "Output folder (created if missing)")->required();
      sub.add_option("--subjects", o->subjects,
                     "Subjects (uoe), sessions of two actors (iemocap) or actors (trinity); "
                     "default 2, trinity 1");
      sub.add_option("--recordings", o->recordings, "Recordings per subject/session (default 2)");
      sub.add_option("--minutes", o->minutes, "Length of each recording in minutes (default 1)");
      sub.add_option("--seed", o->seed, "Random seed (default 1); same seed, same bytes");
      sub.add_option("--sample-rate", o->sample_rate,
                     "Audio rate in Hz (default uoe/iemocap 16000, trinity 44100)");
      sub.add_flag("--truth", o->truth, "Also write the generating prosody (<name>_prosody.csv)");
      sub.add_option("--jobs", o->jobs, "Recordings generated in parallel (default 1)");
      return [o]() {
        motion::data::synth::CorpusOptions c;
        c.layout = motion::data::synth::parse_layout(o->layout);
        c.subjects = o->subjects > 0 ? o->subjects
                     : o->subjects == -1
                         ? (c.layout == motion::data::synth::Layout::kTrinity ? 1 : 2)
                         : o->subjects;
        c.recordings = o->recordings;
        c.minutes = o->minutes;
        c.seed = o->seed;
        c.sample_rate = o->sample_rate;
        c.truth = o->truth;
        c.jobs = o->jobs;
        // The recordings run on LibTorch's intra-op threads (data/synth/corpus.h).
        if (o->jobs > at::get_num_threads()) at::set_num_threads(o->jobs);
        const auto t0 = std::chrono::steady_clock::now();
        const auto s = motion::data::synth::write_corpus(o->out, c);
        const double sec =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        nlohmann::json j;
        j["layout"] = o->layout;
        j["out"] = o->out;
        j["seed"] = c.seed;
        j["recordings"] = s.recordings;
        j["corpus_minutes"] = s.seconds / 60.0;
        j["files"] = s.files.size();
        j["sample_rate"] = c.effective_sample_rate();
        j["elapsed_s"] = sec;
        motion::app::print_json(j);
        return 0;
      };
    });

}  // namespace
