#include <unistd.h>

#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <charconv>
#include <limits>
#include <cmath>
#include <filesystem>

#include "common/scratch_dir.h"
#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/synth/body.h"
#include "libmotion/data/synth/corpus.h"
#include "libmotion/data/synth/fixed.h"
#include "libmotion/data/synth/model.h"
#include "libmotion/data/synth/rng.h"

using namespace motion::data::synth;
namespace fs = std::filesystem;

namespace {

std::array<double, 9> elementary(int axis, double a) {
  const double c = std::cos(a), s = std::sin(a);
  if (axis == 0) return {1, 0, 0, 0, c, -s, 0, s, c};
  if (axis == 1) return {c, 0, s, 0, 1, 0, -s, 0, c};
  return {c, -s, 0, s, c, 0, 0, 0, 1};
}

std::array<double, 9> mul(const std::array<double, 9>& a, const std::array<double, 9>& b) {
  std::array<double, 9> r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}

Conversation conversation(double seconds, uint64_t seed) {
  return generate_conversation(make_subject(seed, 0), make_subject(seed, 1), seconds, seed);
}

}  // namespace

TEST_CASE("the generator is reproducible and its normals have unit moments", "[synth][rng]") {
  Rng a(42), b(42), c(43);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next();
    CHECK(x == b.next());
    differs |= x != c.next();
  }
  CHECK(differs);
  Rng r(7);
  const int n = 200000;
  double s = 0, s2 = 0, u = 0;
  for (int i = 0; i < n; ++i) {
    const double v = r.normal();
    s += v;
    s2 += v * v;
    u += r.uniform();
  }
  CHECK(std::abs(s / n) < 0.01);             // sd of the mean: 1/sqrt(n) = 0.0022
  CHECK(std::abs(s2 / n - 1.0) < 0.015);     // sd of the variance: sqrt(2/n) = 0.0032
  CHECK(std::abs(u / n - 0.5) < 0.003);
  CHECK(derive_seed(1, {2, 3}) != derive_seed(1, {3, 2}));
  CHECK(derive_seed(1, {2, 3}) == derive_seed(1, {2, 3}));
}

TEST_CASE("rotation helpers agree with the matrix exponential and the ZXY product", "[synth][rot]") {
  for (const std::array<double, 3> r : {std::array<double, 3>{0.1, -0.2, 0.3},
                                        std::array<double, 3>{1.2, 0.4, -2.0},
                                        std::array<double, 3>{1e-8, 0, 0}}) {
    auto K = torch::tensor({0.0, -r[2], r[1], r[2], 0.0, -r[0], -r[1], r[0], 0.0},
                           torch::kFloat64).reshape({3, 3});
    auto E = torch::linalg_matrix_exp(K);
    const auto R = rotvec_to_matrix(r);
    for (int i = 0; i < 9; ++i) CHECK(R[i] == Approx(E.view(-1)[i].item<double>()).margin(1e-12));
    const auto back = matrix_to_rotvec(R);
    for (int a = 0; a < 3; ++a) CHECK(back[a] == Approx(r[a]).margin(1e-9));
  }
  const double z = 0.3, x = -0.5, y = 1.1;
  const auto R = mul(mul(elementary(2, z), elementary(0, x)), elementary(1, y));
  const auto e = matrix_to_euler_zxy(R);
  CHECK(e[0] == Approx(z));
  CHECK(e[1] == Approx(x));
  CHECK(e[2] == Approx(y));
}

TEST_CASE("conversations have turns of both parties, syllables at 4-5 Hz, accents", "[synth]") {
  for (double seconds : {5.0, 60.0, 300.0}) {
    for (uint64_t seed : {1u, 2u, 3u}) {
      const auto c = conversation(seconds, seed);
      int count[2] = {0, 0};
      double prev_end = 0;
      for (const auto& t : c.turns) {
        ++count[t.speaker];
        CHECK(t.start >= prev_end);
        CHECK(t.end > t.start);
        CHECK(t.end <= seconds);
        prev_end = t.end;
      }
      CHECK(count[0] > 0);
      CHECK(count[1] > 0);
    }
  }
  const auto c = conversation(300, 9);
  for (int s = 0; s < 2; ++s) {
    const auto& p = c.prosody[s];
    const SubjectStyle& st = s == 0 ? c.target : c.partner;
    double dur = 0;
    for (const auto& y : p.syllables) dur += y.end - y.start;
    const double rate = static_cast<double>(p.syllables.size()) / dur;
    INFO("syllable rate " << rate << " style " << st.syllable_rate);
    CHECK(rate > 3.6);
    CHECK(rate < 5.2);
    // Energy modulation spectrum inside one long phrase-rich stretch: the peak lies in 3-6 Hz.
    auto amp = torch::from_blob(const_cast<float*>(p.amp.data()),
                                {static_cast<int64_t>(p.amp.size())}, torch::kFloat32)
                   .to(torch::kFloat64);
    auto spec = torch::fft::rfft(amp - amp.mean()).abs();
    const int64_t n = amp.size(0);
    auto freqs = torch::arange(spec.size(0), torch::kFloat64) * (100.0 / n);
    auto band = (freqs > 1.0).logical_and(freqs < 20.0);
    const double peak = freqs.masked_select(band)[spec.masked_select(band).argmax()].item<double>();
    INFO("energy modulation peak " << peak << " Hz");
    CHECK(peak > 3.0);
    CHECK(peak < 6.0);
    CHECK(p.accents.size() > 0.15 * p.syllables.size());
    CHECK(p.accents.size() < 0.5 * p.syllables.size());
  }
}

TEST_CASE("synthesised speech has its F0 where the prosody says", "[synth][audio]") {
  const auto c = conversation(30, 4);
  const double sr = 16000;
  const auto x = synthesize_speech(c.prosody[0], 30, sr, 11);
  REQUIRE(x.size(0) == 30 * 16000);
  CHECK(x.abs().max().item<float>() == Approx(0.45f));
  // Autocorrelation pitch of 40 ms frames in the middle of voiced nuclei (independent of the
  // synthesiser's phase accumulator), against the F0 track.
  const auto& p = c.prosody[0];
  int checked = 0, good = 0;
  for (const auto& s : p.syllables) {
    const double mid = 0.5 * (s.onset_end + s.end);
    if (s.end - s.onset_end < 0.1) continue;
    const int64_t a = static_cast<int64_t>((mid - 0.02) * sr);
    auto seg = x.slice(0, a, a + 640).to(torch::kFloat64);
    seg = seg - seg.mean();
    const int64_t lo = static_cast<int64_t>(sr / 400), hi = static_cast<int64_t>(sr / 70);
    std::vector<double> r;
    for (int64_t L = lo; L <= hi; ++L)
      r.push_back((seg.slice(0, 0, 640 - L) * seg.slice(0, L, 640)).sum().item<double>() /
                  static_cast<double>(640 - L));
    // The shortest lag within 85 % of the maximum (avoids sub-harmonic picks).
    const double top = *std::max_element(r.begin(), r.end());
    int64_t lag = lo;
    for (size_t i = 0; i < r.size(); ++i)
      if (r[i] >= 0.85 * top && (i == 0 || r[i] >= r[i - 1]) && (i + 1 == r.size() || r[i] >= r[i + 1])) {
        lag = lo + static_cast<int64_t>(i);
        break;
      }
    const double f0 = p.f0[static_cast<size_t>(mid * p.fps)];
    ++checked;
    if (std::abs(sr / static_cast<double>(lag) - f0) / f0 < 0.06) ++good;
  }
  INFO(good << " of " << checked);
  REQUIRE(checked > 20);
  CHECK(good >= 0.85 * checked);
  // Silence outside the target's turns (except for filter ring-down).
  for (const auto& t : c.turns)
    if (t.speaker == 1 && t.end - t.start > 1.0) {
      const auto seg = x.slice(0, static_cast<int64_t>((t.start + 0.3) * sr),
                               static_cast<int64_t>((t.end - 0.1) * sr));
      CHECK(seg.abs().max().item<float>() < 1e-4f);
    }
}

TEST_CASE("head motion follows the target's prosody with the subject's lag", "[synth][head]") {
  const auto c = conversation(120, 5);
  const auto h = generate_head(c, 100, 5);
  REQUIRE(h.rotvec.size(0) == 12000);
  // The driven pitch correlates best with the style's mix of the drivers shifted by its lag.
  const auto& st = c.target;
  auto d = prosody_drivers(c.prosody[0], 100, 12000).to(torch::kFloat64);
  auto e = st.drive[0] * d.select(1, 0) / 0.5 + st.drive[1] * d.select(1, 1) / 2.0;
  auto pitch = h.driven.select(1, 0);
  int64_t best_lag = -1;
  double best = -2;
  for (int64_t L = 0; L <= 40; ++L) {
    auto a = e.slice(0, 0, 12000 - L), b = pitch.slice(0, L, 12000);
    const double r = torch::corrcoef(torch::stack({a, b})).index({0, 1}).item<double>();
    if (r > best) {
      best = r;
      best_lag = L;
    }
  }
  INFO("best lag " << best_lag << " style lag " << c.target.lag_s);
  CHECK(std::abs(best_lag / 100.0 - c.target.lag_s) <= 0.03);
  CHECK(best > 0.6);
  // Switching the random parts off leaves exactly the driven part (plus the posture).
  HeadConfig det;
  det.drift = det.jitter = det.backchannel = 0;
  const auto hd = generate_head(c, 100, 5, det);
  auto posture = torch::tensor({c.target.posture[0], c.target.posture[1], c.target.posture[2]},
                               torch::kFloat64);
  CHECK(torch::allclose(hd.rotvec - posture, hd.driven, 0, 1e-12));
  // Head-marker losses and the reference pose.
  const auto m = generate_markers(h, 5, 0.2);
  CHECK(torch::isnan(m.positions).any().item<bool>());
  CHECK(!torch::isnan(m.positions[m.reference]).any().item<bool>());
  CHECK(m.relative[m.reference].abs().max().item<double>() < 1e-9);
}

TEST_CASE("beat gestures peak at the pitch accents", "[synth][body]") {
  const auto c = conversation(120, 6);
  const auto h = generate_head(c, 60, 6);
  const auto b = generate_body(c, h, 6);
  const auto& sk = genea_like_skeleton();
  REQUIRE(sk.size() == 64);
  REQUIRE(b.channels.size(1) == 6 + 3 * 63);
  REQUIRE(b.channels.size(0) == 7200);
  int64_t fore = -1;
  for (size_t j = 0; j < sk.size(); ++j)
    if (sk[j].name == "RightForeArm") fore = static_cast<int64_t>(j);
  // Elbow flexion (Yrotation) minus its 1 s moving average: high-passed, it peaks at accents.
  auto flex = b.channels.select(1, 6 + 3 * (fore - 1) + 2).abs();
  auto smooth = torch::avg_pool1d(flex.view({1, 1, -1}), 61, 1, 30, false, false).view(-1);
  auto hp = flex - smooth;
  double at = 0, off = 0;
  int na = 0, no = 0;
  for (double ta : c.prosody[0].accents) {
    const int64_t k = static_cast<int64_t>(std::lround(ta * 60));
    if (k < 30 || k + 30 >= 7200) continue;
    at += hp[k].item<double>();
    ++na;
    off += hp[k + 21].item<double>();  // 350 ms later
    ++no;
  }
  REQUIRE(na > 20);
  INFO("mean at accents " << at / na << ", 350 ms later " << off / no);
  CHECK(at / na > 2.0);
  CHECK(at / na > off / no + 2.0);
}

TEST_CASE("a corpus is byte-identical for a seed and complete in every layout", "[synth][corpus]") {
  const fs::path tmp = ::motion::testing::scratch_path("synth_test");
  fs::remove_all(tmp);
  for (Layout layout : {Layout::kUoe, Layout::kIemocap, Layout::kTrinity}) {
    CorpusOptions o;
    o.layout = layout;
    o.subjects = 2;
    o.recordings = 1;
    o.minutes = 0.1;
    o.seed = 3;
    o.truth = true;
    const auto a = write_corpus((tmp / "a").string(), o);
    o.jobs = 2;
    const auto b = write_corpus((tmp / "b").string(), o);
    REQUIRE(a.files == b.files);
    REQUIRE(a.recordings == 2);
    for (const auto& f : a.files) {
      INFO(f);
      CHECK(motion::core::hash_file((tmp / "a" / f).string()) ==
            motion::core::hash_file((tmp / "b" / f).string()));
    }
    o.seed = 4;
    const auto c = write_corpus((tmp / "c").string(), o);
    CHECK(motion::core::hash_file((tmp / "a" / a.files[0]).string()) !=
          motion::core::hash_file((tmp / "c" / c.files[0]).string()));
    fs::remove_all(tmp);
  }
  // The UoE files read back through core's CSV reader with the documented columns.
  CorpusOptions o;
  o.subjects = 1;
  o.recordings = 1;
  o.minutes = 0.5;
  write_corpus(tmp.string(), o);
  motion::core::CsvReadOptions nan_ok;
  nan_ok.allow_nan = true;
  const auto m = motion::core::read_csv((tmp / "A/rec01_markers.csv").string(), nan_ok);
  CHECK(m.rows() == 3000);
  CHECK(m.columns.size() == 13);
  CHECK(m.columns[1] == "LFHD_x");
  const auto h = motion::core::read_csv((tmp / "A/rec01_head.csv").string());
  CHECK(h.columns == std::vector<std::string>{"time", "rx", "ry", "rz"});
  const auto t = motion::core::read_csv((tmp / "A/rec01_turns.csv").string());
  CHECK(t.columns == std::vector<std::string>{"start", "end", "speaker"});
  fs::remove_all(tmp);
  CorpusOptions bad;
  bad.minutes = 0.01;
  CHECK_THROWS_AS(write_corpus(tmp.string(), bad), motion::UsageError);
  CHECK_THROWS_AS(parse_layout("UOE"), motion::UsageError);
}

TEST_CASE("append_fixed writes the characters of std::to_chars fixed", "[synth]") {
  // The reference is the standard library's correctly rounded std::to_chars.
  auto ref = [](double v, int d) {
    char buf[400];
    auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, d);
    REQUIRE(r.ec == std::errc());
    return std::string(buf, r.ptr);
  };
  auto got = [](double v, int d) {
    std::string s;
    append_fixed(s, v, d);
    return s;
  };
  Rng rng(5);
  for (int d : {0, 2, 3, 4, 6, 7, 9})
    for (int k = 0; k < 20000; ++k) {
      const double mag = std::pow(10.0, rng.uniform(-8, 9));
      const double v = (rng.uniform() < 0.5 ? -1 : 1) * mag * rng.uniform();
      if (got(v, d) != ref(v, d)) FAIL("v " << v << " decimals " << d << ": " << got(v, d) << " vs " << ref(v, d));
    }
  // Exact ties, values rounding to (minus) zero, large and non-finite values.
  for (double v : {0.03125, -0.03125, 0.5, 2.5, -2.5, 1.00005, 0.0, -0.0, -0.00001, 1e-300, 123456789.12345,
                   1e17, -1e300, 9.99995, 0.99999999, std::numeric_limits<double>::infinity(),
                   std::nan("")})
    for (int d : {0, 1, 3, 4, 7})
      CHECK(got(v, d) == ref(v, d));
}
