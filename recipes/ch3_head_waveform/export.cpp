#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/corpus.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/synthesis.h"
#include "recipes/ch3_head_waveform/ch3.h"
#include "recipes/common/models.h"

namespace motion::recipes::ch3 {
namespace fs = std::filesystem;

namespace {

// The audio file of recording `id` of `subject` (IoError naming the corpus if absent).
std::string recording_audio(const CorpusSpec& spec, const std::string& root,
                            const std::string& subject, const std::string& id) {
  const auto scan = data::scan_corpus(data::layout_from_string(spec.layout), root);
  for (const auto& r : scan.recordings)
    if (r.subject == subject && r.id == id) return r.audio;
  throw IoError(root, "no recording " + id + " of subject " + subject);
}

}  // namespace

json export_system(const Config& c, const data::PreparedData& s, const CorpusSpec& spec,
                   const std::string& corpus_root, const std::string& out) {
  // The run directory (libmotion/export/from_run.h): the subject's model folder, holding the
  // CCCAE, the regressor on its bottleneck and the post-filter; `motion export --run` can
  // export it again.
  const std::string run_dir = out + "/models/" + s.name;
  exporting::RunManifest m;
  m.encoder_dir = "cccae" + std::to_string(c.width);
  m.regressor_dir = "M_CCCAE";
  m.postfilter_dir = "postfilter";
  m.encoder_model = model_node(c.cccae);
  m.encoder_model.apply_override("bottleneck=" + std::to_string(c.width));
  m.encoder_model.apply_override("input_dim=" + std::to_string(s.dims("wave")));
  m.regressor_model = model_node(c.regressor);
  m.regressor_model.apply_override("feature_dim=" + std::to_string(c.width));
  m.regressor_model.apply_override("hidden=" + list_text(c.regressor_hidden));
  m.postfilter_model = model_node(c.postfilter);
  m.sample_rate = 4000;
  m.fps = c.fps;
  m.info = {{"recipe", "ch3_head_waveform"}, {"system", "M_CCCAE + post-filter"}};
  exporting::write_run_manifest(run_dir, m, s.feature_norm.at("wave"), s.feature_norm.at("wav_cccae"),
                                s.motion_norm);
  // waveform (4 kHz) -> frames -> normalise -> encoder -> normalise -> context ±C -> regressor
  // -> post-filter overlap-add -> de-normalise, checked against the C++ reference evaluation.
  fs::create_directories(out + "/model");
  const std::string pt = out + "/model/m_cccae_" + s.name + ".pt";
  auto info = exporting::export_run(run_dir, pt);
  info["run_dir"] = run_dir;

  // The first held-out recording synthesised by the exported file: the target speaker's
  // channel (0), resampled to the model's rate; motion as CSV with the model's channel names.
  const std::string id = s.test_ids.front();
  const std::string wav = recording_audio(spec, corpus_root, s.name, id);
  const std::string motion_out = out + "/synth/" + id + ".csv";
  fs::create_directories(out + "/synth");
  auto model = exporting::Model::load(pt);
  const auto audio = exporting::load_audio_for_model(wav, model.sample_rate(), 0);
  auto y = model.forward(audio.samples);
  core::write_csv(motion_out, y, model.channels());
  info["synth"] = {{"motion", motion_out}, {"audio", wav}, {"frames", y.size(0)},
                   {"seconds", static_cast<double>(audio.samples.size(0)) / model.sample_rate()}};
  return info;
}

}  // namespace motion::recipes::ch3
