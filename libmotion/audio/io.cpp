#include "libmotion/audio/io.h"

#include <sndfile.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <filesystem>
#include <limits>
#include <sstream>
#include <vector>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"

namespace motion::audio {
namespace {

struct SndFile {
  SNDFILE* f = nullptr;
  ~SndFile() {
    if (f) sf_close(f);
  }
};

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

}  // namespace

Audio read_audio(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw IoError(path, "no such file");
  if (std::filesystem::is_directory(path, ec)) throw IoError(path, "is a folder, not an audio file");
  SF_INFO info{};
  SndFile file;
  file.f = sf_open(path.c_str(), SFM_READ, &info);
  if (!file.f) throw IoError(path, std::string("cannot read audio: ") + sf_strerror(nullptr));
  if (info.channels <= 0) throw IoError(path, "audio file has no channels");
  if (info.samplerate <= 0) throw IoError(path, "audio file has no valid sample rate");
  if (info.frames <= 0) throw IoError(path, "audio file holds no samples");
  // libsndfile caps the frame count of a truncated WAV/AIFF to what is present and notes the
  // declared size in its log ("data : 96000 (should be 47920)"); that is an error here.
  char log[8192] = {0};
  sf_command(file.f, SFC_GET_LOG_INFO, log, sizeof(log));
  {
    std::istringstream lines{std::string(log)};
    std::string line;
    while (std::getline(lines, line)) {
      const auto p = line.find_first_not_of(" \t");
      if (p == std::string::npos) continue;
      const std::string l = line.substr(p);
      if ((l.rfind("data", 0) == 0 || l.rfind("SSND", 0) == 0) && l.find("should be") != std::string::npos)
        throw IoError(path, "audio file is truncated (" + l + ")");
    }
  }
  sf_command(file.f, SFC_SET_NORM_FLOAT, nullptr, SF_TRUE);
  const int64_t n = info.frames, c = info.channels;
  // The header's claim is checked before anything is allocated for it (docs/limits.md); the
  // samples are then read in blocks, so that a header lying below the limit (a FLAC stream
  // declaring hours it does not hold) costs only what the file really decodes to.
  const int64_t max_samples = core::input_limits().audio_samples;
  if (n > max_samples / c)
    throw IoError(path, core::limit_message("audio header declares " + std::to_string(n) + " frames x " +
                                                std::to_string(c) + " channels: sample count",
                                            n > std::numeric_limits<int64_t>::max() / c ? std::numeric_limits<int64_t>::max() : n * c, max_samples,
                                            "MOTION_MAX_AUDIO_SAMPLES"));
  std::vector<float> interleaved;
  const int64_t block = std::max<int64_t>(1, (int64_t{1} << 20) / c);  // frames per read (4 MB)
  sf_count_t got = 0;
  while (got < n) {
    const int64_t want = std::min(block, n - got);
    interleaved.resize(static_cast<size_t>((got + want) * c));
    const sf_count_t r = sf_readf_float(file.f, interleaved.data() + got * c, want);
    if (r <= 0) break;
    got += r;
  }
  interleaved.resize(static_cast<size_t>(got * c));
  if (got != n)
    throw IoError(path, "audio file is truncated or corrupt: read " + std::to_string(got) +
                            " of " + std::to_string(n) + " sample frames");
  if (sf_error(file.f) != SF_ERR_NO_ERROR)
    throw IoError(path, std::string("cannot decode audio: ") + sf_strerror(file.f));
  Audio a;
  a.sample_rate = info.samplerate;
  // Copy out of the interleaved buffer (a view of it would dangle for mono files).
  a.samples = torch::empty({c, n}, torch::kFloat32);
  a.samples.copy_(torch::from_blob(interleaved.data(), {n, c}, torch::kFloat32).t());
  return a;
}

torch::Tensor channel(const Audio& audio, int64_t c) {
  if (!audio.samples.defined() || audio.samples.dim() != 2)
    throw ShapeError("audio samples must be [channels, n]");
  if (c < 0 || c >= audio.channels())
    throw ShapeError("channel " + std::to_string(c) + " requested, but the audio has " +
                     std::to_string(audio.channels()) + " channel(s)");
  return audio.samples[c].contiguous();
}

torch::Tensor mix_down(const Audio& audio) {
  if (!audio.samples.defined() || audio.samples.dim() != 2 || audio.channels() == 0)
    throw ShapeError("audio samples must be [channels, n] with at least one channel");
  if (audio.channels() == 1) return audio.samples[0].contiguous();
  return audio.samples.mean(0).contiguous();
}

torch::Tensor select_channel(const Audio& audio, int64_t c) {
  if (c == -1) return mix_down(audio);
  return channel(audio, c);
}

void write_audio(const std::string& path, const Audio& audio, const WriteOptions& options) {
  if (!audio.samples.defined() || audio.samples.dim() < 1 || audio.samples.dim() > 2)
    throw ShapeError(path + ": audio samples must be [n] or [channels, n]");
  if (!audio.samples.is_floating_point())
    throw ShapeError(path + ": audio samples must be floating point in [-1, 1]");
  if (!(audio.sample_rate > 0) || audio.sample_rate > 1e7 ||
      audio.sample_rate != std::floor(audio.sample_rate))
    throw ShapeError(path + ": sample rate must be a positive integer number of Hz, got " +
                     std::to_string(audio.sample_rate));
  torch::Tensor s = audio.samples.dim() == 1 ? audio.samples.unsqueeze(0) : audio.samples;
  if (s.size(0) < 1 || s.size(0) > 1024) throw ShapeError(path + ": bad channel count");
  const std::string ext = lower_extension(path);
  int major = 0;
  if (ext == ".wav") major = SF_FORMAT_WAV;
  else if (ext == ".flac") major = SF_FORMAT_FLAC;
  else if (ext == ".ogg") major = SF_FORMAT_OGG;
  else throw IoError(path, "unknown audio extension '" + ext + "' (use .wav, .flac or .ogg)");
  int sub = 0;
  if (major == SF_FORMAT_OGG) {
    sub = SF_FORMAT_VORBIS;
  } else {
    switch (options.format) {
      case SampleFormat::kPcm16: sub = SF_FORMAT_PCM_16; break;
      case SampleFormat::kPcm24: sub = SF_FORMAT_PCM_24; break;
      case SampleFormat::kFloat32:
        if (major == SF_FORMAT_FLAC) throw IoError(path, "FLAC cannot hold float samples");
        sub = SF_FORMAT_FLOAT;
        break;
    }
  }
  // Interleave [n, channels] float32.
  torch::Tensor inter = s.to(torch::kFloat32).t().contiguous();
  const int64_t n = inter.size(0), c = inter.size(1);
  {
    // One pass over the float buffer (torch::isfinite on [C, n] made several).
    const float* v = inter.data_ptr<float>();
    bool finite = true;
    for (int64_t i = 0; i < n * c; ++i) finite &= std::isfinite(v[i]);
    if (!finite) throw ShapeError(path + ": audio samples contain NaN or infinity");
  }

  core::AtomicOutput out(path);
  SF_INFO info{};
  info.samplerate = static_cast<int>(audio.sample_rate);
  info.channels = static_cast<int>(c);
  info.format = major | sub;
  if (!sf_format_check(&info)) throw IoError(path, "libsndfile cannot write this format");
  {
    SndFile file;
    file.f = sf_open(out.temp_path().c_str(), SFM_WRITE, &info);
    if (!file.f) throw IoError(path, std::string("cannot create audio file: ") + sf_strerror(nullptr));
    sf_command(file.f, SFC_SET_CLIPPING, nullptr, SF_TRUE);
    sf_count_t wrote = sf_writef_float(file.f, inter.data_ptr<float>(), n);
    if (wrote != n) throw IoError(path, std::string("write failed: ") + sf_strerror(file.f));
    sf_write_sync(file.f);
  }
  out.commit();
}

}  // namespace motion::audio
