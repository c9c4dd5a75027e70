#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <filesystem>

#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/from_run.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/nn/postfilter.h"
#include "recipes/ch5_body_ddcccae/ch5.h"

namespace motion::recipes::ch5 {
namespace fs = std::filesystem;

// The run directory `motion export --run` turns into one model file (docs/export.md, system
// body_ddcccae): export.yaml naming the networks' folders and architectures, and the
// normalisers — waveform frames at `sample_rate` Hz, `fps` motion frames per second, the
// modelled columns and the training value of the others. Returns the folder.
std::string write_export_dir(const Context& c, const BodyData& d, const DdSystem& s, const std::string& system,
                             double sample_rate, double fps, const std::string& dir) {
  if (!(sample_rate > 0))
    throw ConfigError(c.cfg.file(), c.cfg.line(), "data.features.wave.sample_rate",
                              "an exported system needs a fixed waveform rate (> 0)");
  fs::create_directories(dir);
  auto rel = [&](const std::string& p) { return fs::relative(p, dir).generic_string(); };
  exporting::BodyRunManifest m;
  m.encoder_dir = rel(s.encoder_dir);
  m.regressor_dir = rel(s.regressor_dir);
  m.postfilter_dir = rel(postfilter_dir(c, d));
  m.encoder_model = s.encoder_model;
  m.regressor_model = s.regressor_model;
  m.postfilter_model = postfilter_model(c, d);
  m.sample_rate = sample_rate;
  m.fps = fps;
  m.channels = d.all_channels;
  m.modelled = d.channels;
  m.representation = d.representation;
  // The corpus skeleton with its first frame (the pose of the joints the system does not
  // drive, as in synthesis below) at the recipe's frame rate: recorded in the exported file
  // (docs/export.md, "Skeleton").
  motion::Bvh skeleton = motion::read_bvh(d.skeleton_bvh);
  skeleton.motion = skeleton.motion.slice(0, 0, 1).clone();
  skeleton.frame_time = 1.0 / fps;
  motion::write_bvh((fs::path(dir) / "skeleton.bvh").string(), skeleton);
  m.skeleton = "skeleton.bvh";
  m.info = {{"recipe", "ch5_body_ddcccae"}, {"system", system + " + post-filter"},
            {"joints", d.joints()}, {"modelled_columns", d.motion_dims()}};
  exporting::write_body_run_manifest(dir, m, d.feature_norm.at("wave"), s.embedding_norm, d.motion_norm,
                                             d.all_mean);
  return dir;
}

// The D-DCCCAE system trained on joint rotations (rotation vectors), run on held-out audio; BVH
// in the corpus skeleton at the recipe's frame rate, the joints outside the modelled ones at the
// reference pose. Also writes the exportable run directory of the system.
json synthesis(const Context& c, const BodyData& data, const std::string& corpus_root, const StageRunner& runner) {
  data::LoadConfig rot_lc = c.lc;
  rot_lc.body_representation = c.synth_rep;
  BodyData rot = data.representation == c.synth_rep ? data : data::prepare_body_corpus(corpus_root, rot_lc, c.cfg.child("split"));
  auto s = train_dd_system(c, rot, 0.0, "D-DCCCAE");
  auto pf_net = train_postfilter(c, rot);
  nn::AutoencoderFilter filter(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(pf_net));
  auto skeleton = motion::resample(motion::read_bvh(rot.skeleton_bvh), c.fps);
  std::vector<std::string> audio = rot.held_out_audio;
  audio.insert(audio.end(), c.extra_audio.begin(), c.extra_audio.end());
  if (audio.empty()) throw ConfigError(c.sy.file(), c.sy.line(), c.sy.key_path("audio"),
                                               "no held-out audio: name test takes in split.test or files here");
  auto fc = c.lc.features;
  fc.kind = audio::FeatureKind::kWave;
  fc.fps = c.fps;
  // The exportable run directory of this system (`motion export --run RUN/export/M_D-DCCCAE`),
  // and, when the tables' systems are on rotations too, of the cross-embedding variant.
  json exports = json::object();
  exports["M_D-DCCCAE"] = write_export_dir(c, rot, s, "M_D-DCCCAE", fc.wave.sample_rate, c.fps,
                                           runner.path("export/M_D-DCCCAE"));
  if (data.representation == c.synth_rep) {
    auto v = train_dd_system(c, rot, c.beta_variant, "D-DCCCAE+emb");
    exports["M_D-DCCCAE+emb"] = write_export_dir(c, rot, v, "M_D-DCCCAE+emb", fc.wave.sample_rate, c.fps,
                                                 runner.path("export/M_D-DCCCAE+emb"));
  }
  json files = json::array();
  for (const auto& wav : audio) {
    const auto a = audio::read_audio(wav);
    const auto wave = rot.feature_norm["wave"].apply(audio::compute_features(fc, audio::mix_down(a), a.sample_rate), torch::kFloat32);
    torch::Tensor z;
    {
      torch::NoGradGuard ng;
      z = filter.apply(dd_predict(s, wave, rot.motion_dims()));
    }
    const torch::Tensor full = rot.to_full(z);
    // The motion itself ([T, D] rotation vectors, radians, columns as channels in export.yaml).
    core::write_npy(runner.path("synth/" + fs::path(wav).stem().string() + ".npy"), full);
    motion::Clip clip;
    clip.data = full.to(torch::kFloat64);
    clip.fps = c.fps;
    clip.channels = rot.all_channels;
    clip.representation = motion::Representation::kRotvec;
    const auto bvh = motion::bvh_from_rotvec_clip(skeleton, clip);
    const std::string path = runner.path("synth/" + fs::path(wav).stem().string() + ".bvh");
    motion::write_bvh(path, bvh);
    // Read back: the written file parses and holds what was meant.
    const auto back = motion::read_bvh(path);
    if (back.frames() != clip.frames() || back.joints.size() != skeleton.joints.size())
      throw ShapeError(path + ": read back " + std::to_string(back.frames()) + " frames of " +
                               std::to_string(back.joints.size()) + " joints");
    const double secs = a.duration();
    files.push_back({{"audio", wav}, {"bvh", path}, {"frames", back.frames()}, {"fps", back.fps()},
                     {"joints", back.joints.size()}, {"seconds", secs}});
    spdlog::info("synthesised {} ({:.1f} s) -> {}", wav, secs, path);
  }
  return json{{"files", files}, {"skeleton", rot.skeleton_bvh}, {"export", exports}};
}

}  // namespace motion::recipes::ch5
