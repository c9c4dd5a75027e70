#pragma once
// FGD's learned feature space from a finished `motion train` run (docs/metrics.md, "FGD"): the
// run's chunk autoencoder (a postfilter-type model, models/fgd_ae.yaml) as a core::ChunkEncoder
// and the motion statistics it was trained on, for eval::FgdExtractor.
#include <string>

#include "libmotion/core/normalizer.h"
#include "libmotion/core/chunk_encoder.h"

namespace motion::train {

struct ChunkEncoderRun {
  core::ChunkEncoder encoder;  // source = the run folder
  core::Normalizer motion_norm;  // unfitted when the run did not standardise the motion
};

// dir holds config.yaml, model.pt and, when the run standardised the motion,
// motion_normalizer.json. IoError naming the missing file; ConfigError naming config.yaml's
// model.type when the run is not a postfilter (chunk autoencoder) run.
ChunkEncoderRun load_chunk_encoder(const std::string& dir);

}  // namespace motion::train
