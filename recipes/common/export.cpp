#include "recipes/common/export.h"

#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/synth.h"

namespace motion::recipes {

nlohmann::json export_head_pipeline(const ExportInputs& in, const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path run_dir = fs::path(in.cccae_dir).parent_path();
  for (const auto* d : {&in.regressor_dir, &in.postfilter_dir})
    if (fs::path(*d).parent_path() != run_dir)
      throw UsageError("export: " + *d + " is not in the run directory " + run_dir.string() +
                       " of " + in.cccae_dir);
  exporting::RunManifest m;
  m.encoder_dir = fs::path(in.cccae_dir).filename().string();
  m.regressor_dir = fs::path(in.regressor_dir).filename().string();
  m.postfilter_dir = fs::path(in.postfilter_dir).filename().string();
  m.encoder_model = in.cccae_model;
  m.regressor_model = in.regressor_model;
  m.postfilter_model = in.postfilter_model;
  m.sample_rate = in.sample_rate;
  m.fps = in.fps;
  m.info = {{"recipe", "ch3_head_waveform"}, {"system", "M_CCCAE + post-filter"}};
  exporting::write_run_manifest(run_dir.string(), m, in.wave_norm, in.embedding_norm, in.motion_norm);
  auto j = exporting::export_run(run_dir.string(), path);
  j["run_dir"] = run_dir.string();
  return j;
}

nlohmann::json synthesise_file(const std::string& model_path, const std::string& audio_path,
                               const std::string& out_path) {
  auto model = exporting::Model::load(model_path);
  // The target speaker's channel (0), resampled to the model's rate.
  const auto audio = exporting::load_audio_for_model(audio_path, model.sample_rate(), 0);
  auto y = model.forward(audio.samples);
  core::write_csv(out_path, y, model.channels());
  return {{"motion", out_path}, {"audio", audio_path}, {"frames", y.size(0)},
          {"seconds", static_cast<double>(audio.samples.size(0)) / model.sample_rate()}};
}

}  // namespace motion::recipes
