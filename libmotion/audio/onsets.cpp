#include "libmotion/audio/onsets.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "libmotion/core/error.h"

namespace motion::audio {

void OnsetOptions::validate() const {
  if (!(window_ms > 0) || !std::isfinite(window_ms)) throw UsageError("onsets: window_ms must be > 0");
  if (!(hop_ms > 0) || !std::isfinite(hop_ms)) throw UsageError("onsets: hop_ms must be > 0");
  if (peak_radius < 1) throw UsageError("onsets: peak_radius must be >= 1");
  if (mean_multiplier < 1) throw UsageError("onsets: mean_multiplier must be >= 1");
  if (!std::isfinite(threshold)) throw UsageError("onsets: threshold must be finite");
}

Onsets spectral_flux_onsets(const torch::Tensor& mono, double sample_rate, const OnsetOptions& o) {
  o.validate();
  if (!(sample_rate > 0) || !std::isfinite(sample_rate)) throw UsageError("onsets: sample_rate must be > 0");
  if (!mono.defined() || mono.dim() != 1 || mono.numel() == 0)
    throw ShapeError("onsets: the signal must be mono [n] with samples");
  const int64_t W = std::max<int64_t>(2, std::lround(o.window_ms * sample_rate / 1000));
  const int64_t H = std::max<int64_t>(1, std::lround(o.hop_ms * sample_rate / 1000));
  auto x = mono.to(torch::kFloat64).contiguous();
  const int64_t n = x.size(0);
  const int64_t frames = n <= W ? 1 : 1 + (n - W + H - 1) / H;
  const int64_t padded = (frames - 1) * H + W;
  if (padded > n) x = torch::cat({x, torch::zeros({padded - n}, torch::kFloat64)});
  auto framed = x.unfold(0, W, H);  // [frames, W]
  auto window = torch::hann_window(W, /*periodic=*/true, torch::kFloat64);
  auto mag = torch::fft::rfft(framed * window, c10::nullopt, 1).abs();  // [frames, W/2 + 1]
  auto flux = torch::zeros({frames}, torch::kFloat64);
  if (frames > 1)
    flux.slice(0, 1).copy_((mag.slice(0, 1) - mag.slice(0, 0, frames - 1)).clamp_min(0).sum(1));
  Onsets out;
  out.frame_rate = sample_rate / static_cast<double>(H);
  const double sd = frames > 1 ? flux.std(/*unbiased=*/false).item<double>() : 0.0;
  if (!(sd > 1e-12 * std::max(1.0, flux.abs().max().item<double>()))) {
    out.flux = torch::zeros({frames}, torch::kFloat64);
    return out;  // no change of spectrum anywhere: no onsets
  }
  out.flux = (flux - flux.mean()) / sd;
  const double* f = out.flux.data_ptr<double>();
  const int64_t w = o.peak_radius, m = o.mean_multiplier;
  for (int64_t i = 1; i < frames; ++i) {
    const int64_t lo = std::max<int64_t>(0, i - w), hi = std::min<int64_t>(frames - 1, i + w);
    bool is_max = f[i] > f[i - 1];
    for (int64_t k = lo; k <= hi && is_max; ++k) is_max = f[k] <= f[i];
    if (!is_max) continue;
    const int64_t mlo = std::max<int64_t>(0, i - m * w);
    double mean = 0;
    for (int64_t k = mlo; k <= hi; ++k) mean += f[k];
    mean /= static_cast<double>(hi - mlo + 1);
    if (f[i] >= mean + o.threshold)
      out.times.push_back((static_cast<double>(i * H) + 0.5 * static_cast<double>(W)) / sample_rate);
  }
  return out;
}

}  // namespace motion::audio
