#pragma once
// One training run from a YAML configuration, as `motion train` performs it (docs/models.md):
// loads a corpus of any layout through data::load_corpus (or NPY/CSV arrays), splits it
// (data::make_split), prepares the split's training and validation segments with the
// library's data preparation (data::prepare_recordings, or data::standardise for arrays:
// data/prepare.h — features and motion standardised with training-set statistics), cuts
// items as the network's layout asks (train::sequence_dataset: LayoutDataset over
// data::WindowDataset / data::SequenceDataset, speaking frames only by default), trains, and
// leaves in the run folder:
//   config.yaml         the resolved configuration (model inlined, --set overrides applied,
//                       corpus paths absolute)
//   train.log           the log lines of the run (appended on resume)
//   feature_normalizer.json, motion_normalizer.json   core::Normalizer statistics
//   checkpoint.pt, best.pt, model.pt, metrics.jsonl   (see trainer.h)
//   final_metrics.json  summary of the run
//
// Configuration:
//   model: PATH.yaml or an inline map (nn/factory.h); a path is relative to the config file
//   data:
//     corpus:                      # a corpus (docs/corpora.md) ...
//       layout: uoe                # uoe | iemocap | trinity
//       root: PATH                 # relative to the config file
//       load: {...}                # data::LoadConfig keys (features, fps, speaking, cache_dir, ...)
//       skip_incomplete: false
//     split: {...} or PATH.yaml    # data::SplitConfig (mode per_subject | listed | middle)
//     # ... or arrays: train: [{features: F.npy, motion: M.npy, mask: K.npy}], valid: [...]
//     # (mask optional: 1 = the frame may train, as the speaking mask)
//     windows:
//       edge: clamp                # clamp | zero | drop (data/windows.h)
//       hop: 1                     # frames between item anchors
//       speaking_only: true        # thesis §3.4: speaking frames only
//       speaking_reach: 20         # Fig. 3.2: t ± 20 speaking as well (within the
//                                  # segment); 0: the frame alone
//       valid_only: true           # no gap frame in the target window
//       min_length: 1              # sequence chunks shorter than this are dropped
//     normalize_features: true
//     embedding_run: RUN_DIR       # a finished cccae / double_dcccae run (relative to the
//                                  # config file): the features become its encoder output
//                                  # (wave embeddings, thesis ch. 5), computed from the corpus
//                                  # features standardised with RUN_DIR's statistics and
//                                  # stacked as it trained; a frame_to_sequence model then
//                                  # starts from the double DCCCAE's motion decoder.
//     normalize_motion: true
//   train: TrainerOptions keys (trainer.h)
// Features may be omitted (arrays) or not computed (load.compute_features: false) for networks
// that train on motion alone (the post-filter).
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "libmotion/dist/process_group.h"
#include "libmotion/train/trainer.h"

namespace motion::train {

struct RunOptions {
  std::string config;                  // YAML file
  std::string out;                     // run folder (created if absent)
  std::vector<std::string> overrides;  // "a.b=value", applied after the model is inlined
  bool resume = false;                 // continue from out/checkpoint.pt
  int progress = -1;                   // overrides train.progress when >= 0
  // true: the intra-op threads are set to the network's measured default
  // (core::network_intra_op_default of its kind) once the network is built; `motion train`
  // sets it for a one-process run unless --threads or MOTION_INTRA_OP_THREADS chose a count.
  bool network_threads = false;
  // Called after every optimiser step with the global step count (Trainer::set_step_hook);
  // returning false stops the run at once without saving.
  std::function<bool(int64_t)> step_hook;
  // world_size > 1: this process is one rank of a data-parallel run (docs/distributed.md).
  // Every rank loads the data and builds the network itself; they meet after that (rendezvous
  // with a fingerprint of the configuration without its paths, and of the data: item counts,
  // normaliser statistics, target variance). Rank 0 alone writes the run folder (and decides
  // about --resume, sending the checkpoint to the others); rank R > 0 logs to train.rankR.log.
  // final_metrics.json then holds world_size and rank_steps (each rank's optimiser steps).
  dist::GroupOptions dist;
};

struct RunSummary {
  FitResult fit;
  nlohmann::json metrics;  // what final_metrics.json holds
};

// Throws ConfigError / IoError / ShapeError / UsageError with file, key or shape. A run folder
// holding a checkpoint needs resume = true, and resume needs the same resolved configuration.
RunSummary run_training(const RunOptions& options);

}  // namespace motion::train
