#pragma once
// Sample-rate conversion with libsoxr (SoX resampler, "high quality" recipe: 20-bit precision,
// passband to 91.3 % of the lower Nyquist frequency, linear phase, stopband attenuation beyond
// 120 dB). E.g. 44.1 / 48 / 22.05 / 16 kHz -> 4 kHz for the thesis's waveform features.
#include <torch/types.h>

#include <cstdint>

struct soxr;

namespace motion::audio {

// x: [n] or [channels, n] floating point; returns float32 of the same rank with
// n' = round(n * to / from) samples per channel (the signal's start is sample 0 in both rates;
// the filter delay is compensated by libsoxr). from == to returns a float32 copy.
// ShapeError on bad shapes or non-positive rates; motion::Error if libsoxr fails.
torch::Tensor resample(const torch::Tensor& x, double from, double to);

// The output length resample() produces for n input samples.
int64_t resampled_length(int64_t n, double from, double to);

// StreamResampler(from, to).delay_seconds(), without a resampler: measured on the first call
// for a rate pair and kept for the process (the measurement takes 8 ms from 16 kHz, 70 ms from
// 44.1 kHz, 0.3 s from 192 kHz to 4 kHz), so a server can measure the pairs it expects before
// it listens (serve::Server) instead of in its first session. ShapeError as StreamResampler.
double stream_delay_seconds(double from, double to);

// The same conversion of one mono signal that arrives in chunks (live input): push() takes the
// next samples and returns those of the output that are ready, finish() the rest. The output
// is resample() of the whole signal: the same filter (libsoxr HQ), round(n * to / from)
// samples in all, the filter delay compensated, so the first output samples wait for
// delay_seconds() of input. from == to passes the samples through.
class StreamResampler {
 public:
  StreamResampler(double from, double to);  // ShapeError on non-positive rates
  ~StreamResampler();
  StreamResampler(const StreamResampler&) = delete;
  StreamResampler& operator=(const StreamResampler&) = delete;

  // x: [n] floating point (n may be 0); returns [k] float32, k >= 0. UsageError after finish().
  torch::Tensor push(const torch::Tensor& x);
  // Ends the input; returns the remaining output samples.
  torch::Tensor finish();
  // The most input, in seconds, the resampler ever holds back: after n input samples at least
  // n * to / from - delay_seconds() * to output samples have come out, whatever the chunking
  // (libsoxr's filter look-ahead plus the block it releases its output in: 0.23 s from 16 kHz,
  // 0.35 s from 44.1 kHz, 0.32 s from 48 kHz to 4 kHz; 0 when from == to). Measured once per
  // rate pair and process by pushing silence one sample at a time through a twin resampler
  // (libsoxr's output count depends only on the input count, not on the chunking) over 2-20 s
  // (60 s when upsampling, whose blocks are longer), rounded up to whole output samples plus
  // one input sample; docs/serve.md ("Latency") gives the figures for each libsoxr recipe.
  double delay_seconds() const { return delay_s_; }

 private:
  double delay_s_ = 0;
  double from_, to_;
  soxr* soxr_ = nullptr;
  int64_t in_ = 0, out_ = 0;
  bool finished_ = false;
};

}  // namespace motion::audio
