#include "libmotion/audio/resample.h"

#include <soxr.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <utility>
#include <vector>

#include "libmotion/core/error.h"

namespace motion::audio {

int64_t resampled_length(int64_t n, double from, double to) {
  return static_cast<int64_t>(std::llround(static_cast<double>(n) * to / from));
}

torch::Tensor resample(const torch::Tensor& x, double from, double to) {
  if (!x.defined() || x.dim() < 1 || x.dim() > 2)
    throw ShapeError("resample: input must be [n] or [channels, n]");
  if (!x.is_floating_point()) throw ShapeError("resample: input must be floating point");
  if (!(from > 0) || !(to > 0) || !std::isfinite(from) || !std::isfinite(to))
    throw ShapeError("resample: sample rates must be positive, got " + std::to_string(from) +
                     " -> " + std::to_string(to));
  torch::Tensor in = (x.dim() == 1 ? x.unsqueeze(0) : x).to(torch::kFloat32).contiguous();
  if (from == to) return (x.dim() == 1 ? in[0] : in).clone();
  const int64_t channels = in.size(0), n = in.size(1);
  const int64_t n_out = resampled_length(n, from, to);
  torch::Tensor out = torch::zeros({channels, n_out}, torch::kFloat32);
  if (n == 0 || n_out == 0) return x.dim() == 1 ? out[0] : out;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t quality = soxr_quality_spec(SOXR_HQ, 0);
  for (int64_t c = 0; c < channels; ++c) {
    size_t done = 0;
    soxr_error_t err = soxr_oneshot(from, to, 1, in[c].data_ptr<float>(), static_cast<size_t>(n),
                                    nullptr, out[c].data_ptr<float>(), static_cast<size_t>(n_out),
                                    &done, &io, &quality, nullptr);
    if (err) throw Error(std::string("resample: libsoxr failed: ") + err);
    // soxr may deliver one sample fewer than the rounded length; the rest stays zero.
  }
  return x.dim() == 1 ? out[0] : out;
}

}  // namespace motion::audio

namespace motion::audio {

namespace {

// Runs `n` samples (or, with in == nullptr, the end of input) through `s`; appends the output.
void drain(soxr_t s, const float* in, size_t n, double ratio, std::vector<float>& out) {
  size_t pos = 0;
  for (;;) {
    const size_t room = static_cast<size_t>(std::ceil((n - pos) * ratio)) + 1024;
    const size_t base = out.size();
    out.resize(base + room);
    size_t idone = 0, odone = 0;
    soxr_error_t err = soxr_process(s, in ? in + pos : nullptr, in ? n - pos : 0, &idone,
                                    out.data() + base, room, &odone);
    if (err) throw Error(std::string("StreamResampler: libsoxr failed: ") + err);
    out.resize(base + odone);
    pos += idone;
    // Done when the input is consumed and the output buffer was not the limit.
    if ((!in || pos == n) && odone < room) return;
  }
}

// StreamResampler::delay_seconds(): the largest n * to / from - out(n) over n, pushing silence
// one sample at a time (out(n), the output after n input samples, does not depend on the chunks).
double measure_hold_back(double from, double to) {
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t quality = soxr_quality_spec(SOXR_HQ, 0);
  soxr_error_t err = nullptr;
  soxr_t twin = soxr_create(from, to, 1, &err, &io, &quality, nullptr);
  if (err || !twin) throw Error(std::string("StreamResampler: libsoxr failed: ") + (err ? err : "no resampler"));
  const double ratio = to / from;
  const float zero = 0.0f;
  std::vector<float> out;
  int64_t in = 0, got = 0;
  double hold = 0, window_s = from < to ? 60.0 : 2.0;
  try {
    while (static_cast<double>(in) < window_s * from) {
      out.clear();
      drain(twin, &zero, 1, ratio, out);
      ++in;
      got += static_cast<int64_t>(out.size());
      hold = std::max(hold, static_cast<double>(in) * ratio - static_cast<double>(got));
      if (from >= to) window_s = std::clamp(8.0 * hold / to, window_s, 20.0);  // a few blocks
    }
  } catch (...) {
    soxr_delete(twin);
    throw;
  }
  soxr_delete(twin);
  // Between the measured release points the hold varies by less than one input sample.
  return std::ceil(hold + std::max(1.0, ratio)) / to;
}

// measure_hold_back, once per rate pair (a bounded cache: clients may declare any rate).
double hold_back_seconds(double from, double to) {
  static std::mutex mutex;
  static std::map<std::pair<double, double>, double> cache;
  {
    std::lock_guard<std::mutex> lock(mutex);
    const auto it = cache.find({from, to});
    if (it != cache.end()) return it->second;
  }
  const double d = measure_hold_back(from, to);
  std::lock_guard<std::mutex> lock(mutex);
  if (cache.size() < 256) cache[{from, to}] = d;
  return d;
}

}  // namespace

double stream_delay_seconds(double from, double to) {
  if (!(from > 0) || !(to > 0) || !std::isfinite(from) || !std::isfinite(to))
    throw ShapeError("StreamResampler: sample rates must be positive, got " + std::to_string(from) +
                     " -> " + std::to_string(to));
  return from == to ? 0.0 : hold_back_seconds(from, to);
}

StreamResampler::StreamResampler(double from, double to) : from_(from), to_(to) {
  delay_s_ = stream_delay_seconds(from, to);
  if (from == to) return;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t quality = soxr_quality_spec(SOXR_HQ, 0);  // as resample()
  soxr_error_t err = nullptr;
  soxr_ = soxr_create(from, to, 1, &err, &io, &quality, nullptr);
  if (err || !soxr_) throw Error(std::string("StreamResampler: libsoxr failed: ") + (err ? err : "no resampler"));
}

StreamResampler::~StreamResampler() {
  if (soxr_) soxr_delete(soxr_);
}

torch::Tensor StreamResampler::push(const torch::Tensor& x) {
  if (finished_) throw UsageError("StreamResampler: push() after finish()");
  if (!x.defined() || x.dim() != 1 || !x.is_floating_point())
    throw ShapeError("StreamResampler: input must be 1-D floating point");
  torch::Tensor in = x.to(torch::kFloat32).contiguous();
  in_ += in.size(0);
  if (!soxr_) {
    out_ += in.size(0);
    return in.clone();
  }
  std::vector<float> out;
  if (in.size(0) > 0) drain(soxr_, in.data_ptr<float>(), static_cast<size_t>(in.size(0)), to_ / from_, out);
  out_ += static_cast<int64_t>(out.size());
  return torch::from_blob(out.data(), {static_cast<int64_t>(out.size())}, torch::kFloat32).clone();
}

torch::Tensor StreamResampler::finish() {
  if (finished_) throw UsageError("StreamResampler: finish() called twice");
  finished_ = true;
  if (!soxr_) return torch::zeros({0}, torch::kFloat32);
  std::vector<float> out;
  drain(soxr_, nullptr, 0, to_ / from_, out);
  // resample()'s length: at most round(n * to / from) samples, a missing last one is zero.
  const int64_t want = resampled_length(in_, from_, to_) - out_;
  out.resize(static_cast<size_t>(std::max<int64_t>(0, want)), 0.0f);
  out_ += static_cast<int64_t>(out.size());
  return torch::from_blob(out.data(), {static_cast<int64_t>(out.size())}, torch::kFloat32).clone();
}

}  // namespace motion::audio
