#pragma once
// An inference pipeline from waveform to motion as data (plain tensors), its plain C++ batch
// evaluation, and its export to ONE TorchScript file (docs/export.md).
//
// A pipeline is a chain of stages, applied in order to a 1-D waveform at `sample_rate` Hz:
//   framing        [n] -> [T, W]: windows of W samples centred on sample c_t = t * hop
//                  (hop = sample_rate / fps, an integer), window [c_t - floor(W/2), ... + W),
//                  zeros outside the signal, T = floor(n * fps / sample_rate + 1e-6): the
//                  frame-count rule of libmotion/audio/framing.h (thesis ch. 3: 25 ms windows,
//                  10 ms shift at 4 kHz -> W = 100, hop = 40).
//   normalize      [T, D] -> (x - mean) / std, per dimension (thesis ch. 3).
//   denormalize    [T, D] -> x * std + mean (back to the dataset's units, e.g. radians).
//   network        [T, D] -> [T, D'], a stack of dense layers (weight [out, in], bias [out],
//                  activation) and unidirectional LSTM layers run over the whole sequence
//                  (PyTorch's gate layout i, f, g, o; zero initial state).
//   context        [T, D] -> [T, (L + R + 1) * D]: row t = x_{t-L}, ..., x_{t+R}, frame-major,
//                  frames beyond the ends replaced by the first/last frame ("edge") or zeros
//                  (thesis ch. 3: the regressor M sees +-25 frames, L = R = 25).
//   window_filter  [T, D] -> [T, D]: the learned post-filter (thesis ch. 3): windows of N frames
//                  with hop H (50 and 25), each flattened frame-major to N * D values, passed
//                  through a network, and overlap-added with per-frame weights w[N]:
//                  y_t = sum_k w[t - kH] f_k[t - kH] / sum_k w[t - kH]. The sequence is padded at
//                  the end with its last frame to K = 1 + ceil(max(0, T - N) / H) windows.
//   block_overlap  [T, F * D] -> [T, D]: the chapter-5 frame-to-sequence output (thesis ch. 5:
//                  decode to 30-frame blocks, overlap-add). Row t is a block of F = L + 1 + R frames
//                  (frame-major) holding frames t - L .. t + R; output frame u is the mean of the
//                  block frames that fall on it, y_u = sum_{t=u-R}^{u+L} b_t[u - t + L] / count,
//                  block frames outside 0..T-1 dropped (nn::overlap_blocks with before = L).
//   fill_columns   [T, D_in] -> [T, D_out]: the modelled columns put back among all columns of
//                  the dataset: y[:, columns[i]] = x[:, i]; every other column holds values[c]
//                  (columns constant over the training frames keep their training value).
#include <torch/types.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace motion::exporting {

// One layer of a network stage.
struct Layer {
  enum class Kind { kDense, kLstm };
  Kind kind = Kind::kDense;
  // Dense: y = act(x W^T + b). weight [out, in], bias [out] (may be undefined).
  torch::Tensor weight, bias;
  std::string activation = "identity";  // identity, relu, tanh, sigmoid, elu, leaky_relu
  // LSTM (one unidirectional layer, hidden size H): w_ih [4H, in], w_hh [4H, H], b_ih, b_hh [4H].
  torch::Tensor w_ih, w_hh, b_ih, b_hh;
  // Dense only, int8 (docs/export.md "int8 models"): the input is clamped to [input_lo,
  // input_hi], a range fixed at export, and quantized to 7-bit unsigned integers with the
  // parameters of int8_input_quant(); the weight to int8_weight_scale() (symmetric, per
  // tensor); products summed in integers, scaled back to float, plus the float bias.
  bool int8 = false;
  double input_lo = 0, input_hi = 0;

  static Layer dense(torch::Tensor weight, torch::Tensor bias, std::string activation);
  static Layer lstm(torch::Tensor w_ih, torch::Tensor w_hh, torch::Tensor b_ih, torch::Tensor b_hh);
  int64_t in_features() const;
  int64_t out_features() const;
};

// The input quantization of an int8 layer with range [lo, hi]: PyTorch's choice of affine
// parameters (ChooseQuantizationParams with reduce_range: the range widened to hold 0, integers
// 0 .. 127, scale = (hi - lo) / 127, the zero point rounded from the end with the smaller
// error), which quantized::linear_dynamic computes from its input's minimum and maximum.
// 7 bits, not 8: without AVX512-VNNI the u8 x s8 products are summed pairwise in saturating
// 16-bit integers (vpmaddubsw), and 2 x 255 x 127 overflows them.
struct Int8Quant {
  double scale = 1;
  int64_t zero_point = 0;
};
Int8Quant int8_input_quant(double lo, double hi);
// Symmetric per-tensor weight scale max|W| / 127 (1 for an all-zero weight). Per tensor: the
// per-channel form of quantized::linear_dynamic on the onednn engine of LibTorch 1.13 gave
// wrong products here (docs/export.md).
double int8_weight_scale(const torch::Tensor& weight);

// The activations a dense layer may use.
const std::vector<std::string>& supported_activations();
// A dense layer's activation applied element-wise, as the exported module computes it
// (torch.relu, torch.tanh, torch.sigmoid, torch.elu with alpha 1, torch.leaky_relu with slope
// 0.01; identity returns x). ShapeError for a name not in supported_activations().
torch::Tensor apply_activation(const torch::Tensor& x, const std::string& name);

struct Stage {
  enum class Kind {
    kFraming, kNormalize, kDenormalize, kNetwork, kContext, kWindowFilter, kBlockOverlap, kFillColumns
  };
  Kind kind = Kind::kNetwork;
  std::string name;  // free text for meta.json, e.g. "encoder"

  int64_t window = 0;  // framing: samples; window_filter: frames
  int64_t hop = 0;     // framing: samples; window_filter: frames
  torch::Tensor mean, std;  // normalize / denormalize: [D]
  std::vector<Layer> layers;  // network; window_filter's network on [K, N * D]
  int64_t left = 0, right = 0;  // context / block_overlap: frames before / after t
  bool zero_pad = false;        // context: zeros instead of the edge frames
  torch::Tensor weights;        // window_filter: overlap-add weights [N] (all > 0)
  torch::Tensor columns;        // fill_columns: [D_in] int64, distinct output columns in [0, D_out)
  torch::Tensor values;         // fill_columns: [D_out] values of the columns not filled from x

  static Stage framing(int64_t window, int64_t hop);
  static Stage normalize(torch::Tensor mean, torch::Tensor std, std::string name = "normalize");
  static Stage denormalize(torch::Tensor mean, torch::Tensor std,
                           std::string name = "denormalize");
  static Stage network(std::vector<Layer> layers, std::string name = "network");
  static Stage context(int64_t left, int64_t right, bool zero_pad = false);
  // weights undefined: uniform (plain averaging of the overlapping windows).
  static Stage window_filter(int64_t window, int64_t hop, std::vector<Layer> layers,
                             torch::Tensor weights = {}, std::string name = "postfilter");
  // Blocks of before + 1 + after frames, block t holding frames t - before .. t + after.
  static Stage block_overlap(int64_t before, int64_t after, std::string name = "block_overlap");
  static Stage fill_columns(torch::Tensor columns, torch::Tensor values,
                            std::string name = "fill_columns");

  bool stateful() const;  // a network with an LSTM layer
  const char* kind_name() const;
};

struct PipelineSpec {
  double sample_rate = 4000;  // Hz of the waveform forward() takes
  double fps = 100;           // motion frames per second
  std::vector<Stage> stages;  // stages[0] must be framing
  std::vector<std::string> channels;  // output dimension names, e.g. rx, ry, rz
  std::string representation = "rotvec";  // rotvec, euler, position, quaternion
  nlohmann::json info = nlohmann::json::object();  // free provenance (run dir, config hash)
  // A body model's skeleton, BVH text as model.h's skeleton_text() makes it (the hierarchy
  // its <joint>_rx/_ry/_rz channels drive and one frame for the other joints); "" for none.
  std::string skeleton;

  // ShapeError naming the stage when sizes do not chain or a stage is malformed.
  void validate() const;
  // Output dimension (D of the last stage).
  int64_t output_dim() const;
  // Algorithmic latency in seconds: the future input a frame needs (docs/export.md):
  //   (sum of context `right` + sum of (window_filter N - 1) + sum of block_overlap `left`) / fps
  //   + max(W - floor(W/2), hop) / sample_rate  (the end of frame t's window, or the
  //     (t + 1) * hop samples that make frame t exist, whichever is later)
  double latency_seconds() const;
  // Latency in frames (the frame part of the formula above).
  int64_t latency_frames() const;
};

// Runs the pipeline in plain C++ (libtorch tensor ops, explicit loops; no TorchScript):
// waveform [n] float32 at spec.sample_rate -> [T, D] float32. int8 layers are emulated in
// double precision (clamp, round to the integer grid, dequantize, product). ShapeError for audio
// shorter than one frame or a waveform that is not 1-D. `stage_inputs`, when given, receives
// the input of every stage.
torch::Tensor run_reference(const PipelineSpec& spec, const torch::Tensor& waveform,
                            std::vector<torch::Tensor>* stage_inputs = nullptr);

// int8 quantization of a pipeline (`motion export --quantize int8`, docs/export.md).
struct Int8Options {
  // Names of the network / window_filter stages whose dense layers become int8 (the output
  // layer of each stays float: a handful of weights whose rounding would reach the output).
  std::vector<std::string> stages{"regressor"};
  // Speech at the spec's sample rate that fixes the input range of every int8 layer not fed
  // by a tanh / sigmoid / LSTM output (those are [-1, 1] / [0, 1]): the range_quantile and
  // 1 - range_quantile quantiles of its input values over this signal (linear interpolation,
  // as torch.quantile); inputs outside are clamped.
  torch::Tensor calibration;
  // 0: the minimum and maximum. The default 0.001 (the 0.1 and 99.9 % points) keeps a few
  // outlying values from widening the 7-bit grid: on the ch3 demo run of 2026-12-18 the
  // minimum and maximum moved TWV by +0.256, the 0.1 / 99.9 % points by -0.002 (docs/export.md).
  double range_quantile = 0.001;
};
// The spec with those layers marked int8 and their input ranges set. UsageError naming the
// stage when a listed stage does not exist or is not a network, or when a range needs
// calibration and none is given.
PipelineSpec quantize_int8(const PipelineSpec& spec, const Int8Options& options);
// Whether any layer of the spec is int8.
bool has_int8(const PipelineSpec& spec);

}  // namespace motion::exporting
