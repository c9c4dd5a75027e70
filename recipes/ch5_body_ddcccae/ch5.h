#pragma once
// The pieces of the chapter-5 recipe (thesis ch. 5): configuration, the networks of each
// system, the stages' work, the report and the synthesis. main.cpp lists the stages.
#include <nlohmann/json.hpp>
#include <torch/types.h>

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/prepare.h"
#include "libmotion/eval/cca.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/set_cca.h"
#include "libmotion/nn/network.h"
#include "recipes/common/corpus.h"
#include "recipes/common/stages.h"

namespace motion::recipes::ch5 {

using nlohmann::json;
using core::ConfigNode;
using BodyData = data::BodyCorpus;

// Parts the tables use (a Trinity-style corpus has no scored test takes).
const std::vector<std::string>& parts();
const std::vector<std::string>& kinds();  // feature kinds: wave, mfcc

// The configuration, and where the models go.
struct Context {
  std::string out;
  ConfigNode cfg, dc, dd, rg, fs_, pf, fg, an, ev, sy;
  std::string data_key;
  // Table 5.2's local CCA: window and hop (eval), fit protocol, frames and regulariser
  // (analysis.cca_fit, fit_frames, reg; docs/fidelity.md item 2) and its chance level
  // (analysis.chance_repeats time-shuffled repeats; 0: none).
  eval::SetCcaOptions cca;
  eval::CcaChanceOptions chance;
  std::vector<int64_t> stack_widths, dc_widths;
  double beta_variant = 0;
  int64_t fgd_hop = 15;     // frames between FGD chunks (section fgd)
  double beat_sigma = 0.1;  // s, beat-alignment tolerance (section fgd)
  int64_t mfcc_context = 0;
  // ±motion frames the FNN baselines predict (regressor.output_context, default mfcc_context:
  // Table 5.3's "7to7"; 0: one frame; docs/fidelity.md item 1).
  int64_t output_context = 0;
  std::string synth_rep;
  std::vector<std::string> extra_audio;
  data::LoadConfig lc;
  double fps = 20;
  CorpusSpec spec;
  static Context from_config(const ConfigNode& cfg, const std::string& out);
  eval::EvalOptions eval_options(const std::string& representation) const;
};

// The D-DCCCAE system: double DCCCAE encoder, embedding normaliser, frame-to-sequence
// regressor (decoder seeded from the double DCCCAE's motion decoder).
struct DdSystem {
  std::shared_ptr<nn::NetworkImpl> encoder, regressor;
  core::Normalizer embedding_norm;
  int64_t frames = 0, before = 0;
  // Where the networks live and their architectures (for the export manifest).
  std::string encoder_dir, regressor_dir;
  ConfigNode encoder_model, regressor_model;
};

// The model named by `section.model` (recipes::model_node) with the section's `set` entries and
// then `fixed` (sizes that follow from the data) applied on top.
ConfigNode model_node(const ConfigNode& section,
                      const std::vector<std::pair<std::string, std::string>>& fixed = {});
// RUN/models/<representation>/<name>-<hash of the data key and `section_dump`>.
std::string model_dir(const Context& c, const BodyData& d, const std::string& name, const std::string& section_dump);
// Sequences whose features are the given embeddings, standardised by `norm` (fitted here on "train").
std::map<std::string, std::vector<data::Sequence>> with_features(
    const BodyData& d, const std::map<std::string, std::vector<torch::Tensor>>& emb, core::Normalizer& norm);
ConfigNode postfilter_model(const Context& c, const BodyData& d);
std::string postfilter_dir(const Context& c, const BodyData& d);
// FGD's feature extractor (docs/metrics.md): a chunk autoencoder (section fgd, models/fgd_ae.yaml)
// of the standardised modelled motion, trained on the training segments.
std::shared_ptr<nn::NetworkImpl> train_fgd_extractor(const Context& c, BodyData& d);
int64_t fgd_chunk_length(const Context& c);  // the extractor's window, frames

// x [T, D] -> [T, (2c+1)·D]: frames t−c .. t+c, frame-major, clamped at the ends.
torch::Tensor stack_frames(const torch::Tensor& x, int64_t c);
// Local CCA of per-sequence features (already computed) with the motion of the same sequences
// under c.cca's fit protocol (eval::set_local_cca), and its time-shuffled chance level:
// {part: score, part + "_chance": chance, "note": why a score is missing}.
json fitted_feature_cca(const std::map<std::string, std::vector<torch::Tensor>>& feats, const BodyData& d,
                        const Context& c);
std::shared_ptr<nn::NetworkImpl> train_dcccae(const Context& c, BodyData& d, int64_t width);
std::shared_ptr<nn::NetworkImpl> train_ddcccae(const Context& c, BodyData& d, double beta, const std::string& name);
DdSystem train_dd_system(const Context& c, BodyData& d, double beta, const std::string& name);
// Standardised wave features [T, W] -> standardised motion [T, D] through a D-DCCCAE system.
torch::Tensor dd_predict(DdSystem& s, const torch::Tensor& wave, int64_t dim);
std::shared_ptr<nn::NetworkImpl> train_postfilter(const Context& c, BodyData& d);
// Embeddings of every sequence of both parts by an encoder network (run over wave features).
std::map<std::string, std::vector<torch::Tensor>> embed_all(nn::NetworkImpl& net, const BodyData& d);
// The exportable run directory of a system (synthesis.cpp).
std::string write_export_dir(const Context& c, const BodyData& d, const DdSystem& s, const std::string& system,
                             double sample_rate, double fps, const std::string& dir);
std::optional<double> opt(const json& j);

// The D-DCCCAE variants of table 5.2 / 5.3: (name, cross-embedding weight beta).
std::vector<std::pair<std::string, double>> dd_variants(const Context& c);
const std::vector<std::string>& systems();  // table 5.3's systems

// Stage regression: predictions (standardised motion) of every training and validation
// segment under RUN/predictions/<system>/<part>/<id>.npy.
std::string prediction_path(const StageRunner& runner, const std::string& system, const std::string& part,
                            const data::Sequence& q);
json regression(const Context& c, BodyData& data, const StageRunner& runner);
// Stage evaluation: the body post-filter, then MSE, NMSE, local CCA and kinematics (table 5.3);
// beyond the thesis, FGD (learned and raw), diversity and beat alignment (docs/metrics.md).
json evaluation(const Context& c, BodyData& data, const std::string& corpus_root, const StageRunner& runner);

struct ReportInputs {
  std::string corpus_root;
  json stacking, dcccae, ddcccae, results;
  json synthesis;  // the synthesis stage's result: its files are linked as viewers
};
// Frames of motion one block of a D-DCCCAE system predicts (the double DCCCAE's motion_frames).
int64_t dd_block_frames(const Context& c, const BodyData& d);
json write_report(const Context& c, BodyData& data, const ReportInputs& in, const StageRunner& runner);
// Stage synthesis: held-out audio to BVH through the rotation-vector D-DCCCAE system (run before
// the report, which links a viewer per file).
json synthesis(const Context& c, const BodyData& data, const std::string& corpus_root, const StageRunner& runner);

}  // namespace motion::recipes::ch5
