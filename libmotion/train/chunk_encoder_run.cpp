#include "libmotion/train/chunk_encoder_run.h"

#include <filesystem>
#include <memory>

#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/weights.h"

namespace fs = std::filesystem;

namespace motion::train {

ChunkEncoderRun load_chunk_encoder(const std::string& dir) {
  const std::string cfg_file = (fs::path(dir) / "config.yaml").string();
  const std::string weights = (fs::path(dir) / "model.pt").string();
  const std::string norm_file = (fs::path(dir) / "motion_normalizer.json").string();
  for (const auto& f : {cfg_file, weights})
    if (!fs::exists(f)) throw IoError(f, "missing: " + dir + " is not a finished training run");
  auto cfg = core::ConfigNode::load_file(cfg_file);
  const auto model = cfg.child("model");
  if (!model.defined()) throw IoError(cfg_file, "no model: not a training run configuration");
  auto base = nn::build_network(model);
  auto net = std::dynamic_pointer_cast<nn::PostFilterAeImpl>(base);
  if (!net)
    model.fail("type", "an FGD feature extractor is a postfilter (chunk autoencoder) run, got '" +
                           base->kind() + "'");
  nn::load_weights(*net, weights);
  ChunkEncoderRun run{net->chunk_encoder(), {}};
  run.encoder.source = dir;
  if (fs::exists(norm_file)) run.motion_norm = core::Normalizer::load(norm_file);
  return run;
}

}  // namespace motion::train
