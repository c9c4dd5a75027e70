#pragma once
// Audio file I/O through libsndfile: WAV, FLAC, OGG/Vorbis (anything libsndfile opens), any
// sample rate, 8/16/24/32-bit integer and 32/64-bit float samples.
//
// Samples are float32 in [-1, 1] (integer formats are divided by 2^(bits-1) by libsndfile),
// stored channel-major as [channels, n]. UoEMocap-style recordings carry three channels
// (0 target speaker, 1 partner, 2 sync; docs/synthetic_corpora.md): pick one with `channel`,
// or `mix_down`.
#include <torch/types.h>

#include <cstdint>
#include <string>

namespace motion::audio {

struct Audio {
  torch::Tensor samples;  // [channels, n] float32, values in [-1, 1]
  double sample_rate = 0;  // Hz

  int64_t channels() const { return samples.defined() ? samples.size(0) : 0; }
  int64_t frames() const { return samples.defined() ? samples.size(1) : 0; }  // samples per channel
  double duration() const { return sample_rate > 0 ? double(frames()) / sample_rate : 0.0; }
};

// Reads a whole file. IoError naming the file when it cannot be opened or decoded, is empty
// (no samples), has no channels, or is truncated (fewer samples than its header declares).
Audio read_audio(const std::string& path);

// Channel c (0-based) as a contiguous [n] tensor. ShapeError if c is out of range.
torch::Tensor channel(const Audio& audio, int64_t c);
// Mean over channels, [n].
torch::Tensor mix_down(const Audio& audio);
// channel(audio, c) for c >= 0, mix_down(audio) for c == -1 (the command-line convention).
torch::Tensor select_channel(const Audio& audio, int64_t c);

enum class SampleFormat { kPcm16, kPcm24, kFloat32 };

struct WriteOptions {
  SampleFormat format = SampleFormat::kPcm16;
  // Values outside [-1, 1] are clipped for integer formats (libsndfile's clipping mode).
};

// Writes `audio` atomically (temporary file, then rename). The container follows the
// extension: .wav, .flac (integer formats only) or .ogg (Vorbis; format is ignored).
// `samples` may be [n] (mono) or [channels, n], any floating dtype. IoError naming the file on
// failure, ShapeError on bad shapes or a non-positive sample rate.
void write_audio(const std::string& path, const Audio& audio, const WriteOptions& options = {});

}  // namespace motion::audio
