#include "libmotion/export/pipeline.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "libmotion/core/error.h"

namespace motion::exporting {

namespace {

std::string stage_label(size_t i, const Stage& s) {
  return "stage " + std::to_string(i) + " (" + s.kind_name() + (s.name.empty() ? "" : " '" + s.name + "'") + ")";
}

void check_vector(const torch::Tensor& t, int64_t n, const std::string& what) {
  if (!t.defined() || t.dim() != 1 || (n >= 0 && t.size(0) != n))
    throw ShapeError(what + ": expected a vector of " + std::to_string(n) + " values, got " +
                     (t.defined() ? std::to_string(t.dim()) + "-D " + (t.dim() > 0 ? std::to_string(t.size(0)) : std::string("")) : std::string("nothing")));
}

// Output dimension of a stack of layers applied to `in` features; ShapeError on mismatch.
int64_t chain_layers(const std::vector<Layer>& layers, int64_t in, const std::string& where) {
  if (layers.empty()) throw ShapeError(where + ": a network needs at least one layer");
  for (size_t j = 0; j < layers.size(); ++j) {
    const Layer& l = layers[j];
    const std::string lw = where + " layer " + std::to_string(j);
    if (l.kind == Layer::Kind::kDense) {
      if (!l.weight.defined() || l.weight.dim() != 2) throw ShapeError(lw + ": weight must be [out, in]");
      if (l.bias.defined()) check_vector(l.bias, l.weight.size(0), lw + " bias");
      const auto& acts = supported_activations();
      if (std::find(acts.begin(), acts.end(), l.activation) == acts.end())
        throw ShapeError(lw + ": unknown activation '" + l.activation + "'");
    } else {
      if (!l.w_ih.defined() || !l.w_hh.defined() || l.w_ih.dim() != 2 || l.w_hh.dim() != 2 ||
          l.w_hh.size(0) != 4 * l.w_hh.size(1) || l.w_ih.size(0) != l.w_hh.size(0))
        throw ShapeError(lw + ": LSTM weights must be w_ih [4H, in], w_hh [4H, H]");
      check_vector(l.b_ih, l.w_hh.size(0), lw + " b_ih");
      check_vector(l.b_hh, l.w_hh.size(0), lw + " b_hh");
      if (l.int8) throw ShapeError(lw + ": only dense layers can be int8");
    }
    if (l.int8 && !(std::isfinite(l.input_lo) && std::isfinite(l.input_hi) && l.input_lo <= l.input_hi))
      throw ShapeError(lw + ": an int8 layer needs a finite input range lo <= hi");
    if (l.in_features() != in)
      throw ShapeError(lw + ": takes " + std::to_string(l.in_features()) + " inputs, gets " + std::to_string(in));
    in = l.out_features();
  }
  return in;
}

// An int8 dense layer emulated in double precision: the input clamped to the layer's range and
// rounded to the 7-bit grid as quantized::linear_dynamic rounds it (x / scale to nearest, plus
// the zero point), the weight rounded to the int8 grid; the dequantized product plus the bias.
torch::Tensor int8_dense(const Layer& l, const torch::Tensor& x) {
  const float lo = static_cast<float>(l.input_lo), hi = static_cast<float>(l.input_hi);
  const Int8Quant q = int8_input_quant(lo, hi);
  const float inv = 1.0f / static_cast<float>(q.scale);
  const torch::Tensor xq = torch::clamp(torch::round(x.clamp(lo, hi) * inv + static_cast<float>(q.zero_point)), 0, 127);
  const torch::Tensor xd = (xq.to(torch::kFloat64) - static_cast<double>(q.zero_point)) * static_cast<double>(static_cast<float>(q.scale));
  const auto ws = static_cast<float>(int8_weight_scale(l.weight));
  const torch::Tensor wq = torch::clamp(torch::round(l.weight.to(torch::kFloat32) * (1.0f / ws)), -128, 127);
  torch::Tensor y = xd.matmul(wq.to(torch::kFloat64).t() * static_cast<double>(ws));
  if (l.bias.defined()) y = y + l.bias.to(torch::kFloat64);
  return y.to(torch::kFloat32);
}

// Dense layers as matmuls, LSTM layers as an explicit cell loop (an implementation
// independent of aten::lstm, which the TorchScript module uses).
torch::Tensor run_layers(const std::vector<Layer>& layers, torch::Tensor x) {
  for (const Layer& l : layers) {
    if (l.kind == Layer::Kind::kDense) {
      if (l.int8) {
        x = int8_dense(l, x);
      } else {
        x = x.matmul(l.weight.t());
        if (l.bias.defined()) x = x + l.bias;
      }
      x = apply_activation(x, l.activation);
    } else {
      const int64_t h = l.w_hh.size(1), t_len = x.size(0);
      torch::Tensor gates_x = x.matmul(l.w_ih.t()) + l.b_ih + l.b_hh;  // [T, 4H]
      torch::Tensor hs = torch::zeros({1, h}), cs = torch::zeros({1, h});
      torch::Tensor out = torch::empty({t_len, h});
      for (int64_t t = 0; t < t_len; ++t) {
        torch::Tensor g = gates_x.slice(0, t, t + 1) + hs.matmul(l.w_hh.t());
        auto i = torch::sigmoid(g.slice(1, 0, h));
        auto f = torch::sigmoid(g.slice(1, h, 2 * h));
        auto c_new = torch::tanh(g.slice(1, 2 * h, 3 * h));
        auto o = torch::sigmoid(g.slice(1, 3 * h, 4 * h));
        cs = f * cs + i * c_new;
        hs = o * torch::tanh(cs);
        out[t] = hs[0];
      }
      x = out;
    }
  }
  return x;
}

}  // namespace

Int8Quant int8_input_quant(double lo, double hi) {
  // PyTorch's ChooseQuantizationParams (quantized CPU kernels, LibTorch 1.13) with qmin 0,
  // qmax 255 halved by reduce_range; min and max are floats there.
  const int64_t qmin = 0, qmax = 127;
  const double mn = std::min(static_cast<double>(static_cast<float>(lo)), 0.0);
  const double mx = std::max(static_cast<double>(static_cast<float>(hi)), 0.0);
  double scale = (mx - mn) / static_cast<double>(qmax - qmin);
  if (static_cast<float>(scale) == 0.0f || std::isinf(1.0f / static_cast<float>(scale))) scale = 0.1;
  if (scale < 6.1e-5) scale = 6.1e-5;  // its SMALL_SCALE_THRESHOLD; the range is widened around 0 then
  const double zp_from_min = static_cast<double>(qmin) - mn / scale;
  const double zp_from_max = static_cast<double>(qmax) - mx / scale;
  const double err_min = std::abs(static_cast<double>(qmin)) - std::abs(mn / scale);
  const double err_max = std::abs(static_cast<double>(qmax)) - std::abs(mx / scale);
  const double zp = err_min < err_max ? zp_from_min : zp_from_max;
  Int8Quant q;
  q.scale = static_cast<float>(scale);
  q.zero_point = zp < static_cast<double>(qmin) ? qmin : zp > static_cast<double>(qmax) ? qmax : static_cast<int64_t>(std::nearbyint(zp));
  return q;
}

double int8_weight_scale(const torch::Tensor& weight) {
  const double m = weight.abs().max().item<double>();
  return m > 0 ? static_cast<double>(static_cast<float>(m / 127.0)) : 1.0;
}

const std::vector<std::string>& supported_activations() {
  static const std::vector<std::string> acts = {"identity", "relu", "tanh", "sigmoid", "elu", "leaky_relu"};
  return acts;
}

torch::Tensor apply_activation(const torch::Tensor& x, const std::string& a) {
  if (a == "identity") return x;
  if (a == "relu") return torch::relu(x);
  if (a == "tanh") return torch::tanh(x);
  if (a == "sigmoid") return torch::sigmoid(x);
  if (a == "elu") return torch::elu(x);
  if (a == "leaky_relu") return torch::leaky_relu(x, 0.01);
  throw ShapeError("unknown activation '" + a + "'");
}

Layer Layer::dense(torch::Tensor weight, torch::Tensor bias, std::string activation) {
  Layer l;
  l.kind = Kind::kDense;
  l.weight = std::move(weight);
  l.bias = std::move(bias);
  l.activation = std::move(activation);
  return l;
}

Layer Layer::lstm(torch::Tensor w_ih, torch::Tensor w_hh, torch::Tensor b_ih, torch::Tensor b_hh) {
  Layer l;
  l.kind = Kind::kLstm;
  l.w_ih = std::move(w_ih);
  l.w_hh = std::move(w_hh);
  l.b_ih = std::move(b_ih);
  l.b_hh = std::move(b_hh);
  return l;
}

int64_t Layer::in_features() const {
  return kind == Kind::kDense ? weight.size(1) : w_ih.size(1);
}
int64_t Layer::out_features() const {
  return kind == Kind::kDense ? weight.size(0) : w_hh.size(1);
}

Stage Stage::framing(int64_t window, int64_t hop) {
  Stage s;
  s.kind = Kind::kFraming;
  s.name = "framing";
  s.window = window;
  s.hop = hop;
  return s;
}
Stage Stage::normalize(torch::Tensor mean, torch::Tensor std, std::string name) {
  Stage s;
  s.kind = Kind::kNormalize;
  s.name = std::move(name);
  s.mean = std::move(mean);
  s.std = std::move(std);
  return s;
}
Stage Stage::denormalize(torch::Tensor mean, torch::Tensor std, std::string name) {
  Stage s = normalize(std::move(mean), std::move(std), std::move(name));
  s.kind = Kind::kDenormalize;
  return s;
}
Stage Stage::network(std::vector<Layer> layers, std::string name) {
  Stage s;
  s.kind = Kind::kNetwork;
  s.name = std::move(name);
  s.layers = std::move(layers);
  return s;
}
Stage Stage::context(int64_t left, int64_t right, bool zero_pad) {
  Stage s;
  s.kind = Kind::kContext;
  s.name = "context";
  s.left = left;
  s.right = right;
  s.zero_pad = zero_pad;
  return s;
}
Stage Stage::window_filter(int64_t window, int64_t hop, std::vector<Layer> layers,
                           torch::Tensor weights, std::string name) {
  Stage s;
  s.kind = Kind::kWindowFilter;
  s.name = std::move(name);
  s.window = window;
  s.hop = hop;
  s.layers = std::move(layers);
  s.weights = weights.defined() ? std::move(weights) : torch::ones({window});
  return s;
}

Stage Stage::block_overlap(int64_t before, int64_t after, std::string name) {
  Stage s;
  s.kind = Kind::kBlockOverlap;
  s.name = std::move(name);
  s.left = before;
  s.right = after;
  s.window = before + 1 + after;
  return s;
}
Stage Stage::fill_columns(torch::Tensor columns, torch::Tensor values, std::string name) {
  Stage s;
  s.kind = Kind::kFillColumns;
  s.name = std::move(name);
  s.columns = std::move(columns);
  s.values = std::move(values);
  return s;
}

bool Stage::stateful() const {
  if (kind != Kind::kNetwork) return false;
  return std::any_of(layers.begin(), layers.end(), [](const Layer& l) { return l.kind == Layer::Kind::kLstm; });
}

const char* Stage::kind_name() const {
  switch (kind) {
    case Kind::kFraming: return "framing";
    case Kind::kNormalize: return "normalize";
    case Kind::kDenormalize: return "denormalize";
    case Kind::kNetwork: return "network";
    case Kind::kContext: return "context";
    case Kind::kWindowFilter: return "window_filter";
    case Kind::kBlockOverlap: return "block_overlap";
    case Kind::kFillColumns: return "fill_columns";
  }
  return "?";
}

void PipelineSpec::validate() const {
  if (!(sample_rate > 0) || !(fps > 0) || !std::isfinite(sample_rate) || !std::isfinite(fps))
    throw ShapeError("pipeline: sample_rate and fps must be positive");
  if (stages.empty() || stages[0].kind != Stage::Kind::kFraming)
    throw ShapeError("pipeline: the first stage must be framing");
  int64_t dim = 0;
  for (size_t i = 0; i < stages.size(); ++i) {
    const Stage& s = stages[i];
    const std::string where = "pipeline " + stage_label(i, s);
    switch (s.kind) {
      case Stage::Kind::kFraming: {
        if (i != 0) throw ShapeError(where + ": framing must be the first stage only");
        if (s.window < 1) throw ShapeError(where + ": window must be at least one sample");
        const double hop = sample_rate / fps;
        if (std::abs(hop - std::round(hop)) > 1e-9 || s.hop != std::llround(hop))
          throw ShapeError(where + ": hop must equal sample_rate / fps = " + std::to_string(hop) +
                           " and be an integer, got " + std::to_string(s.hop));
        dim = s.window;
        break;
      }
      case Stage::Kind::kNormalize:
      case Stage::Kind::kDenormalize:
        check_vector(s.mean, dim, where + " mean");
        check_vector(s.std, dim, where + " std");
        if (s.kind == Stage::Kind::kNormalize && !(s.std.abs().min().item<double>() > 0))
          throw ShapeError(where + ": std must be non-zero");
        break;
      case Stage::Kind::kNetwork:
        dim = chain_layers(s.layers, dim, where);
        break;
      case Stage::Kind::kContext:
        if (s.left < 0 || s.right < 0) throw ShapeError(where + ": negative context");
        dim *= s.left + s.right + 1;
        break;
      case Stage::Kind::kWindowFilter: {
        if (s.window < 1 || s.hop < 1 || s.hop > s.window)
          throw ShapeError(where + ": need 1 <= hop <= window");
        for (const Layer& l : s.layers)
          if (l.kind != Layer::Kind::kDense) throw ShapeError(where + ": the window network must be dense");
        const int64_t out = chain_layers(s.layers, s.window * dim, where);
        if (out != s.window * dim)
          throw ShapeError(where + ": the window network must return window * D = " +
                           std::to_string(s.window * dim) + " values, returns " + std::to_string(out));
        check_vector(s.weights, s.window, where + " weights");
        if (!(s.weights.min().item<double>() > 0)) throw ShapeError(where + ": weights must be positive");
        break;
      }
      case Stage::Kind::kBlockOverlap: {
        if (s.left < 0 || s.right < 0 || s.window != s.left + 1 + s.right)
          throw ShapeError(where + ": need before, after >= 0 and a block of before + 1 + after frames");
        if (dim % s.window != 0)
          throw ShapeError(where + ": input width " + std::to_string(dim) + " is not a multiple of the block length " +
                           std::to_string(s.window));
        dim /= s.window;
        break;
      }
      case Stage::Kind::kFillColumns: {
        check_vector(s.columns, dim, where + " columns");
        check_vector(s.values, -1, where + " values");
        const int64_t out = s.values.size(0);
        if (s.columns.scalar_type() != torch::kLong) throw ShapeError(where + ": columns must be int64");
        if (dim > 0) {
          const auto sorted = std::get<0>(s.columns.sort());
          if (sorted[0].item<int64_t>() < 0 || sorted[-1].item<int64_t>() >= out)
            throw ShapeError(where + ": columns must lie in [0, " + std::to_string(out) + ")");
          if (dim > 1 && !(sorted.slice(0, 1) > sorted.slice(0, 0, dim - 1)).all().item<bool>())
            throw ShapeError(where + ": columns must be distinct");
        }
        dim = out;
        break;
      }
    }
  }
  if (!channels.empty() && static_cast<int64_t>(channels.size()) != dim)
    throw ShapeError("pipeline: " + std::to_string(channels.size()) + " channel names for " +
                     std::to_string(dim) + " output dimensions");
}

int64_t PipelineSpec::output_dim() const {
  validate();
  int64_t dim = 0;
  for (const Stage& s : stages) {
    if (s.kind == Stage::Kind::kFraming) dim = s.window;
    else if (s.kind == Stage::Kind::kNetwork) dim = s.layers.back().out_features();
    else if (s.kind == Stage::Kind::kContext) dim *= s.left + s.right + 1;
    else if (s.kind == Stage::Kind::kBlockOverlap) dim /= s.window;
    else if (s.kind == Stage::Kind::kFillColumns) dim = s.values.size(0);
  }
  return dim;
}

int64_t PipelineSpec::latency_frames() const {
  int64_t frames = 0;
  for (const Stage& s : stages) {
    if (s.kind == Stage::Kind::kContext) frames += s.right;
    if (s.kind == Stage::Kind::kWindowFilter) frames += s.window - 1;
    if (s.kind == Stage::Kind::kBlockOverlap) frames += s.left;
  }
  return frames;
}

double PipelineSpec::latency_seconds() const {
  const Stage& f = stages.at(0);
  // Frame t's window ends at sample t * hop + W - floor(W/2), and frame t exists only once the
  // signal reaches (t + 1) * hop samples (T = floor(n / hop)); the later of the two counts.
  return static_cast<double>(latency_frames()) / fps +
         static_cast<double>(std::max(f.window - f.window / 2, f.hop)) / sample_rate;
}

torch::Tensor run_reference(const PipelineSpec& spec, const torch::Tensor& waveform,
                            std::vector<torch::Tensor>* stage_inputs) {
  spec.validate();
  if (!waveform.defined() || waveform.dim() != 1)
    throw ShapeError("pipeline: the waveform must be 1-D (mono samples)");
  torch::NoGradGuard no_grad;
  torch::Tensor x = waveform.to(torch::kFloat32).contiguous();
  if (stage_inputs) stage_inputs->clear();
  for (const Stage& s : spec.stages) {
    if (stage_inputs) stage_inputs->push_back(x);
    switch (s.kind) {
      case Stage::Kind::kFraming: {
        const int64_t n = x.size(0);
        const auto t_len = static_cast<int64_t>(std::floor(static_cast<double>(n) * spec.fps / spec.sample_rate + 1e-6));
        if (t_len < 1)
          throw ShapeError("pipeline: audio too short: " + std::to_string(n) + " samples at " +
                           std::to_string(spec.sample_rate) + " Hz give no frame at " + std::to_string(spec.fps) + " fps");
        torch::Tensor frames = torch::zeros({t_len, s.window});
        auto acc = frames.accessor<float, 2>();
        auto xa = x.accessor<float, 1>();
        for (int64_t t = 0; t < t_len; ++t) {
          const int64_t start = t * s.hop - s.window / 2;
          for (int64_t j = 0; j < s.window; ++j) {
            const int64_t i = start + j;
            if (i >= 0 && i < n) acc[t][j] = xa[i];
          }
        }
        x = frames;
        break;
      }
      case Stage::Kind::kNormalize:
        x = (x - s.mean.to(torch::kFloat32)) / s.std.to(torch::kFloat32);
        break;
      case Stage::Kind::kDenormalize:
        x = x * s.std.to(torch::kFloat32) + s.mean.to(torch::kFloat32);
        break;
      case Stage::Kind::kNetwork:
        x = run_layers(s.layers, x);
        break;
      case Stage::Kind::kContext: {
        const int64_t t_len = x.size(0), d = x.size(1), k = s.left + s.right + 1;
        torch::Tensor out = torch::zeros({t_len, k * d});
        for (int64_t t = 0; t < t_len; ++t) {
          for (int64_t j = 0; j < k; ++j) {
            int64_t u = t - s.left + j;
            if (u < 0 || u >= t_len) {
              if (s.zero_pad) continue;
              u = std::clamp<int64_t>(u, 0, t_len - 1);
            }
            out[t].slice(0, j * d, (j + 1) * d).copy_(x[u]);
          }
        }
        x = out;
        break;
      }
      case Stage::Kind::kWindowFilter: {
        const int64_t t_len = x.size(0), d = x.size(1), nw = s.window, hop = s.hop;
        const int64_t k_count = 1 + (std::max<int64_t>(0, t_len - nw) + hop - 1) / hop;
        torch::Tensor acc = torch::zeros({t_len, d}), wsum = torch::zeros({t_len});
        const torch::Tensor w = s.weights.to(torch::kFloat32);
        for (int64_t k = 0; k < k_count; ++k) {
          torch::Tensor win = torch::empty({nw, d});
          for (int64_t j = 0; j < nw; ++j) win[j] = x[std::min(k * hop + j, t_len - 1)];
          torch::Tensor f = run_layers(s.layers, win.reshape({1, nw * d})).reshape({nw, d});
          for (int64_t j = 0; j < nw && k * hop + j < t_len; ++j) {
            acc[k * hop + j] += w[j] * f[j];
            wsum[k * hop + j] += w[j];
          }
        }
        x = acc / wsum.unsqueeze(1);
        break;
      }
      case Stage::Kind::kBlockOverlap: {
        // Output frame u gathers frame j of block t = u + left - j, for every such t in 0..T-1.
        const int64_t t_len = x.size(0), nb = s.window, d = x.size(1) / nb;
        torch::Tensor out = torch::zeros({t_len, d});
        for (int64_t u = 0; u < t_len; ++u) {
          int64_t count = 0;
          for (int64_t j = 0; j < nb; ++j) {
            const int64_t t = u + s.left - j;
            if (t < 0 || t >= t_len) continue;
            out[u] += x[t].slice(0, j * d, (j + 1) * d);
            ++count;
          }
          out[u] /= static_cast<double>(count);
        }
        x = out;
        break;
      }
      case Stage::Kind::kFillColumns: {
        torch::Tensor out = s.values.to(torch::kFloat32).unsqueeze(0).repeat({x.size(0), 1});
        auto idx = s.columns.accessor<int64_t, 1>();
        for (int64_t i = 0; i < x.size(1); ++i) out.select(1, idx[i]).copy_(x.select(1, i));
        x = out;
        break;
      }
    }
  }
  return x;
}

bool has_int8(const PipelineSpec& spec) {
  for (const Stage& s : spec.stages)
    for (const Layer& l : s.layers)
      if (l.int8) return true;
  return false;
}

namespace {

// The q and 1 - q quantiles of all values of x (linear interpolation between the sorted values,
// as torch.quantile, which refuses inputs above 2^24 values); q = 0: minimum and maximum.
std::pair<double, double> quantile_range(const torch::Tensor& x, double q) {
  const torch::Tensor s = std::get<0>(x.flatten().to(torch::kFloat64).sort());
  const auto n = s.size(0);
  auto at = [&](double p) {
    const double pos = p * static_cast<double>(n - 1);
    const auto i = static_cast<int64_t>(std::floor(pos));
    const int64_t j = std::min<int64_t>(i + 1, n - 1);
    const double a = s[i].item<double>(), b = s[j].item<double>();
    return a + (b - a) * (pos - static_cast<double>(i));
  };
  return {at(q), at(1 - q)};
}

}  // namespace

PipelineSpec quantize_int8(const PipelineSpec& spec, const Int8Options& options) {
  spec.validate();
  if (!(options.range_quantile >= 0 && options.range_quantile < 0.5))
    throw UsageError("int8: the range quantile must be in [0, 0.5), got " + std::to_string(options.range_quantile));
  PipelineSpec out = spec;
  std::vector<size_t> chosen;
  for (const std::string& name : options.stages) {
    size_t found = spec.stages.size();
    for (size_t i = 0; i < spec.stages.size(); ++i)
      if (spec.stages[i].name == name) found = i;
    if (found == spec.stages.size()) {
      std::string names;
      for (const Stage& s : spec.stages) names += (names.empty() ? "" : ", ") + s.name;
      throw UsageError("int8: no stage named '" + name + "' (the stages: " + names + ")");
    }
    const Stage& s = spec.stages[found];
    if (s.kind != Stage::Kind::kNetwork && s.kind != Stage::Kind::kWindowFilter)
      throw UsageError("int8: " + stage_label(found, s) + " has no network to quantize");
    chosen.push_back(found);
  }
  std::vector<torch::Tensor> inputs;  // each stage's input on the calibration signal
  if (options.calibration.defined()) {
    if (options.calibration.dim() != 1 || options.calibration.size(0) == 0)
      throw UsageError("int8: the calibration waveform must be 1-D and non-empty");
    run_reference(spec, options.calibration, &inputs);
  }
  torch::NoGradGuard no_grad;
  for (const size_t i : chosen) {
    const Stage& s = spec.stages[i];
    std::vector<Layer>& layers = out.stages[i].layers;
    // The network's input on the calibration signal: the stage input, or for a post-filter
    // its windows of N frames (the values of the stage input, flattened frame-major).
    torch::Tensor x;
    if (!inputs.empty()) {
      x = inputs[i];
      if (s.kind == Stage::Kind::kWindowFilter) {
        const int64_t t = x.size(0), d = x.size(1);
        const int64_t k = 1 + (std::max<int64_t>(0, t - s.window) + s.hop - 1) / s.hop;
        const int64_t total = (k - 1) * s.hop + s.window;
        const torch::Tensor xp = torch::cat({x, x.slice(0, t - 1).expand({total - t, d})});
        x = xp.unfold(0, s.window, s.hop).transpose(1, 2).reshape({k, s.window * d});
      }
    }
    for (size_t j = 0; j + 1 < layers.size(); ++j) {
      Layer& l = layers[j];
      if (l.kind != Layer::Kind::kDense) {
        if (x.defined()) x = run_layers({l}, x);
        continue;
      }
      const Layer* prev = j > 0 ? &layers[j - 1] : nullptr;
      if (prev && (prev->kind == Layer::Kind::kLstm || prev->activation == "tanh")) {
        l.input_lo = -1, l.input_hi = 1;  // tanh and the LSTM's o * tanh(c)
      } else if (prev && prev->activation == "sigmoid") {
        l.input_lo = 0, l.input_hi = 1;
      } else {
        if (!x.defined())
          throw UsageError("int8: " + stage_label(i, s) + " layer " + std::to_string(j) +
                           " takes an unbounded input; its range needs a calibration waveform (--calibration AUDIO)");
        const auto [lo, hi] = quantile_range(x, options.range_quantile);
        l.input_lo = lo;
        l.input_hi = hi;
      }
      if (x.defined()) x = run_layers({l}, x);  // the float layer: the next layer's input
      l.int8 = true;
    }
  }
  out.validate();
  return out;
}

}  // namespace motion::exporting
