#include "libmotion/data/synth/model.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/data/synth/processes.h"
#include "libmotion/data/synth/rng.h"

namespace motion::data::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kControlFps = 100.0;

// Formants (F1, F2, F3) of five vowels for an adult male voice, Hz (Peterson & Barney-like).
constexpr float kVowels[5][3] = {
    {730, 1090, 2440},  // a
    {530, 1840, 2480},  // e
    {270, 2290, 3010},  // i
    {570, 840, 2410},   // o
    {300, 870, 2240},   // u
};
constexpr float kBandwidths[3] = {80, 100, 160};

double clampd(double x, double lo, double hi) { return std::min(hi, std::max(lo, x)); }

// Frames k with k / fps in [a, b).
int64_t first_frame(double a, double fps) { return static_cast<int64_t>(std::ceil(a * fps)); }

// Centred moving average of width w frames (edges use the available frames).
std::vector<float> moving_average(const std::vector<float>& x, int64_t w) {
  const int64_t n = static_cast<int64_t>(x.size());
  std::vector<double> c(n + 1, 0.0);
  for (int64_t i = 0; i < n; ++i) c[i + 1] = c[i] + x[i];
  std::vector<float> y(n);
  const int64_t h = w / 2;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t a = std::max<int64_t>(0, i - h), b = std::min<int64_t>(n, i - h + w);
    y[i] = static_cast<float>((c[b] - c[a]) / static_cast<double>(b - a));
  }
  return y;
}

// Linear interpolation of a control-rate track at fractional frame p (0 outside).
double interp(const float* x, int64_t n, double p) {
  if (p < 0 || n == 0) return 0.0;
  const int64_t k = static_cast<int64_t>(p);
  if (k >= n - 1) return k == n - 1 ? x[n - 1] : 0.0;
  const double f = p - static_cast<double>(k);
  return x[k] + f * (x[k + 1] - x[k]);
}

std::vector<Turn> sample_turns(Rng& rng, double duration, const ProsodyConfig& c) {
  std::vector<Turn> turns;
  double t = rng.uniform(0.1, 0.5);
  int speaker = rng.bernoulli(0.5) ? 1 : 0;
  while (t < duration - 0.6) {
    const double median = speaker == 0 ? c.turn_median_s : 0.9 * c.turn_median_s;
    const double len = clampd(rng.lognormal(median, 0.5), 1.5, 12.0);
    const double end = std::min(t + len, duration - 0.05);
    if (end - t >= 0.5) turns.push_back({t, end, speaker});
    t = end + clampd(rng.lognormal(c.turn_gap_s, 0.5), 0.05, 1.5);
    speaker = 1 - speaker;
  }
  // Short recordings: make sure both parties speak (split the single turn).
  bool has[2] = {false, false};
  for (const auto& tr : turns) has[tr.speaker] = true;
  if (!(has[0] && has[1]) && !turns.empty()) {
    Turn a = turns.front();
    const double mid = 0.5 * (a.start + a.end);
    turns = {{a.start, mid - 0.05, a.speaker}, {mid + 0.05, a.end, 1 - a.speaker}};
  }
  return turns;
}

Prosody sample_prosody(Rng& rng, const std::vector<Turn>& turns, int speaker,
                       const SubjectStyle& style, double duration, const ProsodyConfig& c) {
  Prosody p;
  p.fps = kControlFps;
  const int64_t n = static_cast<int64_t>(std::ceil(duration * p.fps)) + 1;
  p.f0.assign(n, static_cast<float>(style.f0_base));
  p.amp.assign(n, 0.f);
  p.noise.assign(n, 0.f);
  p.voiced.assign(n, 0.f);
  const float fs = static_cast<float>(style.formant_scale);
  p.formants.assign(n, {500.f * fs, 1500.f * fs, 2500.f * fs});
  auto frames = [&](double a, double b) {
    return std::make_pair(std::clamp<int64_t>(first_frame(a, p.fps), 0, n),
                          std::clamp<int64_t>(first_frame(b, p.fps), 0, n));
  };
  for (const auto& turn : turns) {
    if (turn.speaker != speaker) continue;
    double t = turn.start;
    while (t < turn.end - 0.3) {
      const double pend = std::min(t + clampd(rng.lognormal(c.phrase_median_s, 0.35), 0.5, 3.5),
                                   turn.end);
      const double level = rng.lognormal(1.0, 0.06);
      // F0 baseline with declination over the phrase.
      {
        auto [a, b] = frames(t, pend);
        for (int64_t k = a; k < b; ++k) {
          const double x = (k / p.fps - t) / (pend - t);
          p.f0[k] = static_cast<float>(style.f0_base * level * (1.0 - c.declination * x));
        }
        for (int64_t k = b; k < n; ++k) p.f0[k] = p.f0[b > 0 ? b - 1 : 0];
      }
      const size_t first_syllable = p.syllables.size();
      double ts = t;
      while (ts < pend - 0.1) {
        Syllable s;
        s.start = ts;
        s.end = std::min(ts + clampd(rng.lognormal(1.0 / style.syllable_rate, 0.25), 0.12, 0.4),
                         pend);
        s.accent = rng.bernoulli(p.syllables.size() == first_syllable
                                     ? std::min(1.0, 2.0 * style.accent_prob)
                                     : style.accent_prob);
        s.onset_end = rng.bernoulli(c.unvoiced_onset_prob)
                          ? s.start + (s.end - s.start) * rng.uniform(0.25, 0.4)
                          : s.start;
        s.vowel = static_cast<int>(rng.below(5));
        s.word_end = rng.bernoulli(0.55);
        p.syllables.push_back(s);
        ts = s.end;
      }
      if (p.syllables.size() == first_syllable) {
        t = pend + 0.2;
        continue;
      }
      p.syllables.back().word_end = p.syllables.back().phrase_end = true;
      for (size_t i = first_syllable; i < p.syllables.size(); ++i) {
        const Syllable& s = p.syllables[i];
        const double x = (s.start - t) / (pend - t);
        const double gain =
            (s.accent ? c.accent_energy : 1.0) * (1.0 - 0.3 * x) * rng.lognormal(1.0, 0.15);
        {  // unvoiced onset
          auto [a, b] = frames(s.start, s.onset_end);
          const double g = 0.35 * rng.lognormal(1.0, 0.2);
          for (int64_t k = a; k < b; ++k) {
            const double u = (k / p.fps - s.start) / (s.onset_end - s.start);
            p.noise[k] = static_cast<float>(g * std::sin(kPi * u));
          }
        }
        {  // voiced nucleus
          auto [a, b] = frames(s.onset_end, s.end);
          for (int64_t k = a; k < b; ++k) {
            const double u = (k / p.fps - s.onset_end) / (s.end - s.onset_end);
            p.amp[k] = static_cast<float>(gain * std::sin(kPi * u));
            p.voiced[k] = 1.f;
          }
        }
        {
          auto [a, b] = frames(s.start, s.end);
          for (int64_t k = a; k < b; ++k)
            for (int j = 0; j < 3; ++j) p.formants[k][j] = kVowels[s.vowel][j] * fs;
        }
        if (s.accent) {
          const double ta = 0.5 * (s.onset_end + s.end);
          p.accents.push_back(ta);
          const double h = c.accent_height * rng.lognormal(1.0, 0.3);
          const double w = c.accent_width_s;
          auto [a, b] = frames(ta - 3 * w, ta + 3 * w);
          for (int64_t k = a; k < b; ++k) {
            const double z = (k / p.fps - ta) / w;
            p.f0[k] += static_cast<float>(style.f0_base * h * std::exp(-0.5 * z * z));
          }
        }
      }
      t = pend + clampd(rng.lognormal(c.pause_median_s, 0.4), 0.12, 0.8);
    }
  }
  return p;
}

}  // namespace

SubjectStyle make_subject(uint64_t seed, int64_t index, int female) {
  Rng r(derive_seed(seed, {1, static_cast<uint64_t>(index)}));
  SubjectStyle s;
  s.index = index;
  s.female = female < 0 ? index % 2 == 0 : female == 1;
  s.f0_base = s.female ? r.uniform(175, 235) : r.uniform(95, 135);
  s.formant_scale = (s.female ? 1.15 : 1.0) * r.uniform(0.95, 1.05);
  s.syllable_rate = r.uniform(4.0, 5.0);
  s.accent_prob = r.uniform(0.22, 0.36);
  s.head_gain = r.uniform(0.7, 1.3);
  s.axis_weights = {1.0, r.uniform(0.3, 0.9), r.uniform(0.15, 0.5)};
  if (r.bernoulli(0.3)) std::swap(s.axis_weights[0], s.axis_weights[1]);  // a "turner"
  s.drive = {r.uniform(0.6, 1.0),  r.sign() * r.uniform(0.3, 0.7),  // pitch <- energy, F0
             r.uniform(-0.5, 0.5), r.uniform(-0.5, 0.5),            // yaw
             r.uniform(-0.4, 0.4), r.uniform(-0.4, 0.4)};           // roll
  s.lag_s = r.uniform(0.1, 0.3);
  s.nod_rate = r.uniform(0.15, 0.5);
  s.drift_sd = r.uniform(0.015, 0.035);
  s.posture = {r.normal(0, 0.05), r.normal(0, 0.05), r.normal(0, 0.03)};
  s.right_handed = r.uniform(0.55, 0.9);
  return s;
}

Conversation generate_conversation(const SubjectStyle& target, const SubjectStyle& partner,
                                   double duration_s, uint64_t seed, const ProsodyConfig& config) {
  if (!(duration_s >= 2.0))
    throw ShapeError("synthetic conversation: duration must be at least 2 s, got " +
                     std::to_string(duration_s));
  Conversation c;
  c.duration_s = duration_s;
  c.target = target;
  c.partner = partner;
  Rng turn_rng(derive_seed(seed, {2}));
  c.turns = sample_turns(turn_rng, duration_s, config);
  for (int s = 0; s < 2; ++s) {
    Rng rng(derive_seed(seed, {3, static_cast<uint64_t>(s)}));
    c.prosody[s] = sample_prosody(rng, c.turns, s, s == 0 ? target : partner, duration_s, config);
  }
  return c;
}

torch::Tensor synthesize_speech(const Prosody& p, double duration_s, double sample_rate,
                                uint64_t seed, const SpeechConfig& config) {
  const int64_t n = static_cast<int64_t>(std::floor(duration_s * sample_rate));
  auto out = torch::zeros({n}, torch::kFloat32);
  float* y = out.data_ptr<float>();
  const int64_t nc = static_cast<int64_t>(p.amp.size());
  if (nc < 2 || n == 0) return out;
  Rng rng(derive_seed(seed, {4}));
  // Differentiated Rosenberg glottal flow (opening 40 %, closing 16 % of the period), tabulated.
  constexpr int kTable = 2048;
  static const std::vector<float> kPulse = [] {
    std::vector<double> flow(kTable + 1);
    constexpr double kOpen = 0.4, kClose = 0.16;
    for (int i = 0; i <= kTable; ++i) {
      const double ph = static_cast<double>(i % kTable) / kTable;
      flow[i] = ph < kOpen            ? 0.5 * (1.0 - std::cos(kPi * ph / kOpen))
                : ph < kOpen + kClose ? std::cos(0.5 * kPi * (ph - kOpen) / kClose)
                                      : 0.0;
    }
    std::vector<float> d(kTable + 1);
    for (int i = 0; i < kTable; ++i) d[i] = static_cast<float>((flow[i + 1] - flow[i]) * kTable);
    d[kTable] = d[0];
    return d;
  }();
  double phase = 0;
  float prev_noise = 0;
  float peak = 0;  // max |sample| before normalisation
  const double inv_rate = 1.0 / sample_rate;
  double y1[3] = {0, 0, 0}, y2[3] = {0, 0, 0};
  double a1[3], a2[3], g[3];
  const double nyq = 0.45 * sample_rate;
  for (int64_t k = 0; k + 1 < nc; ++k) {
    // Samples i with i * fps / sample_rate in [k, k + 1).
    const int64_t i0 = std::min<int64_t>(n, static_cast<int64_t>(std::ceil(k * sample_rate / p.fps)));
    const int64_t i1 =
        std::min<int64_t>(n, static_cast<int64_t>(std::ceil((k + 1) * sample_rate / p.fps)));
    if (i0 >= n) break;
    const bool silent = p.amp[k] == 0 && p.amp[k + 1] == 0 && p.noise[k] == 0 &&
                        p.noise[k + 1] == 0 &&
                        std::abs(y1[2]) + std::abs(y2[2]) + std::abs(y1[1]) + std::abs(y1[0]) < 1e-9;
    if (silent) {  // zeros already; keep the filters at rest
      for (int j = 0; j < 3; ++j) y1[j] = y2[j] = 0;
      continue;
    }
    for (int j = 0; j < 3; ++j) {
      const double F = std::min<double>(p.formants[k][j], nyq);
      const double r = std::exp(-kPi * kBandwidths[j] / sample_rate);
      a1[j] = 2.0 * r * std::cos(2.0 * kPi * F / sample_rate);
      a2[j] = -r * r;
      g[j] = 1.0 - a1[j] - a2[j];
    }
    const double inv = p.fps / sample_rate;
    // Per-frame constants hoisted, the three resonators unrolled into scalars, 1 / rate
    // multiplied rather than divided.
    const double f0a = p.f0[k], df0 = p.f0[k + 1] - f0a;
    const double ampa = p.amp[k], damp = p.amp[k + 1] - ampa;
    const double nza = p.noise[k], dnz = p.noise[k + 1] - nza;
    const double g0 = g[0], g1 = g[1], g2 = g[2], a10 = a1[0], a11 = a1[1], a12 = a1[2];
    const double a20 = a2[0], a21 = a2[1], a22 = a2[2];
    double p0 = y1[0], q0 = y2[0], p1 = y1[1], q1 = y2[1], p2 = y1[2], q2 = y2[2];
    const float* pulse = kPulse.data();
    for (int64_t i = i0; i < i1; ++i) {
      const double f = static_cast<double>(i) * inv - static_cast<double>(k);
      const double f0 = f0a + f * df0;
      const double amp = ampa + f * damp;
      const double nz = nza + f * dnz;
      const double step = f0 * inv_rate;
      phase += step;
      if (phase >= 1.0) phase -= 1.0;
      const double q = phase * kTable;
      const int qi = static_cast<int>(q);
      const double src = pulse[qi] + (q - qi) * (pulse[qi + 1] - pulse[qi]);
      const float white = rng.uniform_pm1();
      // The tabulated derivative is per unit phase; per sample it scales with f0 / rate.
      const double x = amp * (src * step + 0.002 * white);
      const double v0 = g0 * x + a10 * p0 + a20 * q0;
      q0 = p0;
      p0 = v0;
      const double v1 = g1 * v0 + a11 * p1 + a21 * q1;
      q1 = p1;
      p1 = v1;
      const double v2 = g2 * v1 + a12 * p2 + a22 * q2;
      q2 = p2;
      p2 = v2;
      const double fric = nz * 0.5 * (white - prev_noise);
      prev_noise = white;
      const float out_v = static_cast<float>(v2 * 8.0 + fric);
      y[i] = out_v;
      peak = std::max(peak, std::abs(out_v));
    }
    y1[0] = p0, y2[0] = q0, y1[1] = p1, y2[1] = q1, y1[2] = p2, y2[2] = q2;
  }
  if (peak > 0) out.mul_(static_cast<float>(config.peak) / peak);
  return out;
}

torch::Tensor record_channels(const torch::Tensor& target_speech,
                              const torch::Tensor& partner_speech, double sample_rate,
                              uint64_t seed, int64_t channels, const SpeechConfig& config) {
  if (target_speech.sizes() != partner_speech.sizes() || target_speech.dim() != 1)
    throw ShapeError("record_channels: both voices must be [n] of the same length");
  if (channels < 1 || channels > 3) throw ShapeError("record_channels: channels must be 1..3");
  const int64_t n = target_speech.size(0);
  auto out = torch::zeros({channels, n}, torch::kFloat32);
  const float* s0 = target_speech.contiguous().data_ptr<float>();
  const float* s1 = partner_speech.contiguous().data_ptr<float>();
  float* o = out.data_ptr<float>();
  Rng rng(derive_seed(seed, {5}));
  const int64_t d = static_cast<int64_t>(std::lround(config.crosstalk_delay_s * sample_rate));
  const float ct = static_cast<float>(config.crosstalk);
  const float nsd = static_cast<float>(config.mic_noise * std::sqrt(3.0));  // uniform sd
  auto clip = [](float v) { return std::min(1.f, std::max(-1.f, v)); };
  for (int64_t i = 0; i < n; ++i) {
    const float x0 = i >= d ? s0[i - d] : 0.f, x1 = i >= d ? s1[i - d] : 0.f;
    o[i] = clip(s0[i] + ct * x1 + nsd * rng.uniform_pm1());
    if (channels > 1) o[n + i] = clip(s1[i] + ct * x0 + nsd * rng.uniform_pm1());
  }
  if (channels > 2) {
    const int64_t period = static_cast<int64_t>(std::lround(config.sync_period_s * sample_rate));
    const int64_t burst = static_cast<int64_t>(std::lround(0.01 * sample_rate));
    const double half = sample_rate / 2000.0;  // half period of 1 kHz, in samples
    for (int64_t i = 0; i < n; ++i) {
      const int64_t q = i % period;
      if (q < burst)
        o[2 * n + i] = (static_cast<int64_t>(static_cast<double>(q) / half) % 2 == 0) ? 0.5f
                                                                                     : -0.5f;
    }
  }
  return out;
}

torch::Tensor prosody_drivers(const Prosody& p, double fps, int64_t frames) {
  const int64_t nc = static_cast<int64_t>(p.amp.size());
  const int64_t w = static_cast<int64_t>(std::lround(0.15 * p.fps));
  std::vector<float> st(nc);
  // Semitones above the lowest voiced F0 of the recording (the end of a declined phrase).
  float lo = 1e9f;
  for (int64_t k = 0; k < nc; ++k)
    if (p.voiced[k] > 0) lo = std::min(lo, p.f0[k]);
  if (lo == 1e9f) lo = nc ? p.f0[0] : 100.f;
  for (int64_t k = 0; k < nc; ++k)
    st[k] = p.voiced[k] > 0 ? static_cast<float>(12.0 * std::log2(p.f0[k] / lo)) : 0.f;
  const auto e = moving_average(p.amp, w);
  const auto f = moving_average(st, w);
  auto out = torch::zeros({frames, 2}, torch::kFloat32);
  float* o = out.data_ptr<float>();
  for (int64_t t = 0; t < frames; ++t) {
    const double pos = static_cast<double>(t) / fps * p.fps;
    o[2 * t] = static_cast<float>(interp(e.data(), nc, pos));
    o[2 * t + 1] = static_cast<float>(interp(f.data(), nc, pos));
  }
  return out;
}

HeadMotion generate_head(const Conversation& c, double fps, uint64_t seed,
                         const HeadConfig& config) {
  const SubjectStyle& s = c.target;
  const int64_t T = static_cast<int64_t>(std::floor(c.duration_s * fps));
  const Prosody& p = c.prosody[0];
  const int64_t nc = static_cast<int64_t>(p.amp.size());
  auto drv = prosody_drivers(p, p.fps, nc);
  const float* d = drv.data_ptr<float>();
  std::vector<float> de(nc), df(nc);
  for (int64_t k = 0; k < nc; ++k) {
    de[k] = d[2 * k];
    df[k] = d[2 * k + 1];
  }
  Rng rng(derive_seed(seed, {6}));
  constexpr double kScale = 0.1;  // rad per unit of normalised driver
  std::vector<double> driven[3];
  for (int a = 0; a < 3; ++a) driven[a].assign(T, 0.0);
  for (int64_t t = 0; t < T; ++t) {
    const double pos = (static_cast<double>(t) / fps - s.lag_s) * p.fps;
    const double e = interp(de.data(), nc, pos) / 0.5;
    const double f0 = interp(df.data(), nc, pos) / 2.0;
    for (int a = 0; a < 3; ++a)
      driven[a][t] = config.driven * kScale * s.head_gain * s.axis_weights[a] *
                     (s.drive[2 * a] * e + s.drive[2 * a + 1] * f0);
  }
  for (int a = 0; a < 3; ++a) zero_phase_lowpass(driven[a], config.smoothing_hz, fps);
  // Nods at the speaker's own pitch accents, lagged like the rest of the driven part.
  for (double ta : p.accents) {
    const double centre = ta + s.lag_s, w = 0.08;
    const double amp = config.accent_nod * 0.03 * s.head_gain * rng.lognormal(1.0, 0.3);
    const int64_t a = std::max<int64_t>(0, first_frame(centre - 3 * w, fps));
    const int64_t b = std::min<int64_t>(T, first_frame(centre + 3 * w, fps));
    for (int64_t t = a; t < b; ++t) {
      const double z = (static_cast<double>(t) / fps - centre) / w;
      driven[0][t] += amp * s.axis_weights[0] * std::exp(-0.5 * z * z);
    }
  }
  HeadMotion h;
  h.fps = fps;
  h.rotvec = torch::zeros({T, 3}, torch::kFloat64);
  h.translation = torch::zeros({T, 3}, torch::kFloat64);
  h.driven = torch::zeros({T, 3}, torch::kFloat64);
  double* r = h.rotvec.data_ptr<double>();
  double* dv = h.driven.data_ptr<double>();
  for (int a = 0; a < 3; ++a) {
    auto drift = ornstein_uhlenbeck(rng, T, fps, config.drift * s.drift_sd *
                                                     (0.5 + 0.5 * s.axis_weights[a]), 3.0);
    auto jitter = ornstein_uhlenbeck(rng, T, fps, config.jitter * 0.004, 0.05);
    for (int64_t t = 0; t < T; ++t) {
      dv[3 * t + a] = driven[a][t];
      r[3 * t + a] = s.posture[a] + driven[a][t] + drift[t] + jitter[t];
    }
  }
  // Backchannel nods while the partner speaks: down-up cycles of decaying amplitude.
  for (const auto& turn : c.turns) {
    if (turn.speaker != 1) continue;
    double t0 = turn.start + rng.exponential(s.nod_rate);
    while (t0 < turn.end) {
      const double amp = config.backchannel * rng.uniform(0.03, 0.07);
      const double freq = rng.uniform(1.5, 3.0);
      const int cycles = rng.bernoulli(0.5) ? 1 : 2;
      const int64_t a = std::max<int64_t>(0, first_frame(t0, fps));
      const int64_t b = std::min<int64_t>(T, first_frame(t0 + cycles / freq, fps));
      for (int64_t t = a; t < b; ++t) {
        const double u = (static_cast<double>(t) / fps - t0) * freq;
        const double sn = std::sin(kPi * u);
        r[3 * t] += amp * std::pow(0.7, std::floor(u)) * sn * sn;
      }
      t0 += cycles / freq + rng.exponential(s.nod_rate);
    }
  }
  // Head centre: seated height, slow sway, a small lean towards the partner while speaking.
  double* tr = h.translation.data_ptr<double>();
  const double base[3] = {0.0, 1250.0, 0.0};
  for (int a = 0; a < 3; ++a) {
    auto sway = ornstein_uhlenbeck(rng, T, fps, 8.0, 5.0);
    for (int64_t t = 0; t < T; ++t) {
      double v = base[a] + sway[t];
      if (a == 2) v += 15.0 * interp(de.data(), nc, static_cast<double>(t) / fps * p.fps);
      tr[3 * t + a] = v;
    }
  }
  return h;
}

std::array<double, 9> rotvec_to_matrix(const std::array<double, 3>& r) {
  const double th = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  double s, c1;  // sin(th)/th and (1-cos(th))/th^2, with their series near 0
  if (th < 1e-6) {
    s = 1.0 - th * th / 6.0;
    c1 = 0.5 - th * th / 24.0;
  } else {
    s = std::sin(th) / th;
    c1 = (1.0 - std::cos(th)) / (th * th);
  }
  const double x = r[0], y = r[1], z = r[2];
  return {1 - c1 * (y * y + z * z), c1 * x * y - s * z,       c1 * x * z + s * y,
          c1 * x * y + s * z,       1 - c1 * (x * x + z * z), c1 * y * z - s * x,
          c1 * x * z - s * y,       c1 * y * z + s * x,       1 - c1 * (x * x + y * y)};
}

std::array<double, 3> matrix_to_rotvec(const std::array<double, 9>& m) {
  const double tr = m[0] + m[4] + m[8];
  const double c = clampd(0.5 * (tr - 1.0), -1.0, 1.0);
  const double th = std::acos(c);
  const double wx = m[7] - m[5], wy = m[2] - m[6], wz = m[3] - m[1];
  if (th < 1e-6) return {0.5 * wx, 0.5 * wy, 0.5 * wz};
  if (th < kPi - 1e-4) {
    const double k = th / (2.0 * std::sin(th));
    return {k * wx, k * wy, k * wz};
  }
  // Near pi: the axis from the largest diagonal entry of (R + I) / 2.
  const double xx = std::sqrt(std::max(0.0, (m[0] + 1) / 2)),
               yy = std::sqrt(std::max(0.0, (m[4] + 1) / 2)),
               zz = std::sqrt(std::max(0.0, (m[8] + 1) / 2));
  std::array<double, 3> axis;
  if (xx >= yy && xx >= zz)
    axis = {xx, (m[1] + m[3]) / (4 * xx), (m[2] + m[6]) / (4 * xx)};
  else if (yy >= zz)
    axis = {(m[1] + m[3]) / (4 * yy), yy, (m[5] + m[7]) / (4 * yy)};
  else
    axis = {(m[2] + m[6]) / (4 * zz), (m[5] + m[7]) / (4 * zz), zz};
  if (axis[0] * wx + axis[1] * wy + axis[2] * wz < 0)
    for (auto& v : axis) v = -v;
  return {th * axis[0], th * axis[1], th * axis[2]};
}

std::array<double, 3> matrix_to_euler_zxy(const std::array<double, 9>& m) {
  // R = Rz Rx Ry: R[2][1] = sin x, R[2][0] = -cos x sin y, R[2][2] = cos x cos y,
  // R[0][1] = -sin z cos x, R[1][1] = cos z cos x.
  const double x = std::asin(clampd(m[7], -1.0, 1.0));
  const double y = std::atan2(-m[6], m[8]);
  const double z = std::atan2(-m[1], m[4]);
  return {z, x, y};
}

std::vector<std::string> marker_names() { return {"LFHD", "RFHD", "LBHD", "RBHD"}; }

Markers generate_markers(const HeadMotion& head, uint64_t seed, double loss_rate) {
  static constexpr double kLocal[4][3] = {
      {-70, 40, 80}, {70, 40, 80}, {-60, 55, -90}, {60, 75, -90}};
  const int64_t T = head.rotvec.size(0);
  Markers m;
  m.positions = torch::zeros({T, 4, 3}, torch::kFloat64);
  m.relative = torch::zeros({T, 3}, torch::kFloat64);
  double* x = m.positions.data_ptr<double>();
  const double* r = head.rotvec.data_ptr<double>();
  const double* tr = head.translation.data_ptr<double>();
  Rng rng(derive_seed(seed, {7}));
  std::vector<std::array<double, 9>> R(T);
  for (int64_t t = 0; t < T; ++t) {
    R[t] = rotvec_to_matrix({r[3 * t], r[3 * t + 1], r[3 * t + 2]});
    for (int i = 0; i < 4; ++i)
      for (int a = 0; a < 3; ++a) {
        double v = tr[3 * t + a] + 0.2 * rng.normal();
        for (int b = 0; b < 3; ++b) v += R[t][3 * a + b] * kLocal[i][b];
        x[(t * 4 + i) * 3 + a] = v;
      }
  }
  const double nan = std::nan("");
  const double duration = static_cast<double>(T) / head.fps;
  std::vector<bool> lost(T, false);
  for (int i = 0; i < 4; ++i) {
    if (loss_rate <= 0) break;
    double t = rng.exponential(loss_rate);
    while (t < duration) {
      const double len = clampd(rng.lognormal(0.2, 0.8), 0.02, 2.0);
      const int64_t a = first_frame(t, head.fps),
                    b = std::min<int64_t>(T, first_frame(t + len, head.fps));
      for (int64_t k = a; k < b; ++k) {
        lost[k] = true;
        for (int c = 0; c < 3; ++c) x[(k * 4 + i) * 3 + c] = nan;
      }
      t += len + rng.exponential(loss_rate);
    }
  }
  m.reference = 0;
  while (m.reference < T && lost[m.reference]) ++m.reference;
  if (m.reference == T) throw ShapeError("synthetic markers: no frame with every marker present");
  const auto& Rr = R[m.reference];
  double* rel = m.relative.data_ptr<double>();
  for (int64_t t = 0; t < T; ++t) {
    std::array<double, 9> q{};  // R(t) * R(ref)^T
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int k = 0; k < 3; ++k) q[3 * a + b] += R[t][3 * a + k] * Rr[3 * b + k];
    const auto v = matrix_to_rotvec(q);
    for (int a = 0; a < 3; ++a) rel[3 * t + a] = v[a];
  }
  return m;
}

}  // namespace motion::data::synth
