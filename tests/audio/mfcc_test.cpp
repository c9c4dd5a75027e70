// MFCC and FBank against SPTK 3.9 (tests/fixtures/audio, made by make_references.sh) and closed
// forms.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "common/reference_tools.h"
#include "libmotion/audio/framing.h"
#include "libmotion/audio/io.h"
#include "libmotion/audio/mfcc.h"
#include "libmotion/core/error.h"

using namespace motion;
namespace fs = std::filesystem;

namespace {

const std::string kData = std::string(MOTION_TEST_FIXTURES_DIR) + "/audio/";

torch::Tensor read_f32(const std::string& path, int64_t cols) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in.good());
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(bytes.size() % (4 * cols) == 0);
  const int64_t rows = static_cast<int64_t>(bytes.size() / (4 * cols));
  return torch::from_blob(bytes.data(), {rows, cols}, torch::kFloat32).clone();
}

double pearson(const torch::Tensor& a, const torch::Tensor& b) {
  torch::Tensor x = a.to(torch::kFloat64) - a.to(torch::kFloat64).mean();
  torch::Tensor y = b.to(torch::kFloat64) - b.to(torch::kFloat64).mean();
  return ((x * y).sum() / (x.norm() * y.norm())).item<double>();
}

// Compares our static MFCC (mfcc() on the whole signal, so framing is ours too) with SPTK's.
void compare_with_sptk(const std::string& wav, const std::string& ref, double fps,
                       const audio::MfccConfig& base) {
  auto a = audio::read_audio(wav);
  torch::Tensor x = audio::channel(a, 0);
  audio::MfccConfig c = base;
  c.spectral.sample_rate = 0;  // the file's own rate, as SPTK saw it
  c.deltas = false;
  torch::Tensor ours = audio::mfcc(x, a.sample_rate, fps, c);
  torch::Tensor sptk = read_f32(ref, 13);
  INFO(wav << " vs " << ref);
  REQUIRE(ours.size(0) == audio::frame_count(x.size(0), a.sample_rate, fps));
  // SPTK's frame emits frames up to the last sample; ours stop at floor(d * fps).
  REQUIRE(sptk.size(0) >= ours.size(0));
  REQUIRE(sptk.size(0) <= ours.size(0) + 2);
  sptk = sptk.slice(0, 0, ours.size(0));
  for (int64_t k = 0; k < 12; ++k) {
    const double r = pearson(ours.select(1, k), sptk.select(1, k));
    INFO("c" << k + 1 << " r = " << r);
    CHECK(r >= 0.99);
    // Same algorithm in float32 vs SPTK's double: values agree to 1e-2 absolute.
    CHECK((ours.select(1, k) - sptk.select(1, k)).abs().max().item<double>() < 1e-2);
  }
  // Energy: SPTK writes -1e10 for an all-zero frame; libmotion floors at log(1) = 0.
  torch::Tensor e_ref = sptk.select(1, 12), e = ours.select(1, 12);
  torch::Tensor live = e_ref > -1e9;
  REQUIRE(live.sum().item<int64_t>() > ours.size(0) / 2);
  CHECK(pearson(e.masked_select(live), e_ref.masked_select(live)) >= 0.99);
  CHECK((e.masked_select(live) - e_ref.masked_select(live)).abs().max().item<double>() < 1e-3);
  CHECK((e.masked_select(~live) == 0).all().item<bool>());
}

}  // namespace

TEST_CASE("SPTK's mel filterbank: triangles at equal mel spacing", "[audio][mfcc]") {
  torch::Tensor F = audio::sptk_mel_filterbank(20, 512, 16000);
  REQUIRE(F.sizes() == std::vector<int64_t>{20, 257});
  // DC and Nyquist unused; weights in [0, 1]; adjacent filters sum to 1 between the first and
  // last centre.
  CHECK((F.select(1, 0) == 0).all().item<bool>());
  CHECK((F.select(1, 256) == 0).all().item<bool>());
  CHECK((F >= 0).all().item<bool>());
  CHECK((F <= 1).all().item<bool>());
  const double M = 1127.01048 * std::log(1 + 8000.0 / 700), sp = M / 21;
  torch::Tensor col = F.sum(0);
  for (int64_t k = 1; k < 256; ++k) {
    const double m = 1127.01048 * std::log(1 + k * 8000.0 / 256 / 700);
    if (m > sp && m <= 20 * sp) CHECK(col[k].item<double>() == Approx(1.0).margin(1e-12));
  }
  // The peak of filter i is at mel (i + 1) * sp: its heaviest bin is a neighbour of that mel.
  auto mel_of_bin = [](int64_t k) { return 1127.01048 * std::log(1 + k * 8000.0 / 256 / 700); };
  for (int64_t i = 0; i < 20; ++i) {
    const int64_t kmax = F[i].argmax().item<int64_t>();
    INFO("filter " << i << " peaks at bin " << kmax);
    REQUIRE(kmax > 0);
    REQUIRE(kmax < 256);
    CHECK(mel_of_bin(kmax - 1) <= (i + 1) * sp);
    CHECK(mel_of_bin(kmax + 1) >= (i + 1) * sp);
  }
  // A bin exactly at a centre mel would weigh 1; check the rising edge closed form for one bin.
  const int64_t k = 40;
  const double m = 1127.01048 * std::log(1 + k * 8000.0 / 256 / 700);
  const int64_t upper = static_cast<int64_t>(std::ceil(m / sp));
  CHECK(F[upper - 1][k].item<double>() == Approx((m - (upper - 1) * sp) / sp).margin(1e-12));
}

TEST_CASE("static MFCC matches SPTK 3.9 on espeak-ng speech", "[audio][mfcc]") {
  compare_with_sptk(kData + "speech16k.wav", kData + "speech16k.mfcc_l400_p160_n20.f32", 100, {});
}

TEST_CASE("static MFCC matches SPTK on the chapter-5 variant (26 bands, 100 ms, 50 ms hop)",
          "[audio][mfcc]") {
  compare_with_sptk(kData + "speech16k.wav", kData + "speech16k.mfcc_l1600_p800_n26.f32", 20,
                    audio::MfccConfig::chapter5());
}

TEST_CASE("static MFCC matches SPTK on the recorded voice of alsa-utils", "[audio][mfcc]") {
  const std::string wav = "/usr/share/sounds/alsa/Front_Center.wav";
  INFO("needs alsa-utils (scripts/setup.sh)");
  REQUIRE(fs::exists(wav));
  compare_with_sptk(wav, kData + "front_center.mfcc_l1200_p480_n20.f32", 100, {});
}

TEST_CASE("static MFCC matches a live sptk run on a random-pitch tone", "[audio][mfcc]") {
  if (!motion::test::require_tool(std::system("command -v sptk >/dev/null 2>&1") == 0, "sptk")) return;
  const fs::path dir = ::motion::testing::scratch_path("mfcc");
  fs::create_directories(dir);
  // 0.8 s chirp + noise at 8 kHz, given to SPTK as raw float in 16-bit scale.
  torch::manual_seed(3);
  const int64_t n = 6400;
  torch::Tensor t = torch::arange(n, torch::kFloat64) / 8000.0;
  torch::Tensor x = (0.3 * torch::sin(2 * M_PI * (200 * t + 900 * t * t)) + 0.01 * torch::randn({n}, torch::kFloat64))
                        .to(torch::kFloat32);
  const std::string raw = (dir / "x.f32").string(), out = (dir / "y.f32").string();
  {
    torch::Tensor s = (x * 32768).contiguous();
    std::ofstream f(raw, std::ios::binary);
    f.write(reinterpret_cast<const char*>(s.data_ptr<float>()), n * 4);
  }
  const std::string cmd = "sptk frame -l 256 -p 80 " + raw + " | sptk mfcc -l 256 -s 8 -m 12 -n 24 -c 22 -E > " + out;
  REQUIRE(std::system(cmd.c_str()) == 0);
  audio::MfccConfig c;
  c.spectral.sample_rate = 0;
  c.spectral.window_ms = 32;  // 256 samples at 8 kHz
  c.mel_bands = 24;
  c.deltas = false;
  torch::Tensor ours = audio::mfcc(x, 8000, 100, c);
  torch::Tensor ref = read_f32(out, 13).slice(0, 0, ours.size(0));
  CHECK((ours - ref).abs().max().item<double>() < 1e-2);
  fs::remove_all(dir);
}

TEST_CASE("MFCC-39 layout, deltas and the FBank", "[audio][mfcc]") {
  audio::MfccConfig c;
  CHECK(c.dims() == 39);
  auto cols = c.columns();
  REQUIRE(cols.size() == 39);
  CHECK(cols[0] == "c1");
  CHECK(cols[12] == "energy");
  CHECK(cols[13] == "d_c1");
  CHECK(cols[38] == "dd_energy");
  // Deltas of a linear ramp are its slope (inside), of a parabola the second delta is constant.
  torch::Tensor t = torch::arange(20, torch::kFloat64).unsqueeze(1);
  torch::Tensor d = audio::deltas(3.0 * t + 1.0, 2);
  CHECK(torch::allclose(d.slice(0, 2, 18), torch::full({16, 1}, 3.0, torch::kFloat64)));
  torch::Tensor dd = audio::deltas(audio::deltas(t * t, 1), 1);
  CHECK(torch::allclose(dd.slice(0, 3, 17), torch::full({14, 1}, 2.0, torch::kFloat64)));
  // The deltas in mfcc() are those of its static part.
  auto a = audio::read_audio(kData + "speech16k.wav");
  torch::Tensor x = audio::channel(a, 0).slice(0, 0, 16000);
  torch::Tensor full = audio::mfcc(x, 16000, 100, c);
  REQUIRE(full.sizes() == std::vector<int64_t>{100, 39});
  torch::Tensor st = full.slice(1, 0, 13);
  CHECK(torch::allclose(full.slice(1, 13, 26), audio::deltas(st, 2), 1e-5, 1e-5));
  CHECK(torch::allclose(full.slice(1, 26, 39), audio::deltas(audio::deltas(st, 2), 2), 1e-5, 1e-5));
  // FBank: a 1 kHz tone puts its peak in the band whose centre is nearest to 1 kHz in mel.
  torch::Tensor tone = 0.5 * torch::sin(2 * M_PI * 1000.0 * torch::arange(16000, torch::kFloat64) / 16000.0);
  audio::FbankConfig fc;
  fc.bands = 40;
  fc.spectral.sample_rate = 16000;  // the 16 kHz option (the default is the thesis's 4 kHz)
  torch::Tensor fb = audio::log_fbank(tone.to(torch::kFloat32), 16000, 100, fc);
  REQUIRE(fb.sizes() == std::vector<int64_t>{100, 40});
  const double sp = 1127.01048 * std::log(1 + 8000.0 / 700) / 41;
  const int64_t want = std::llround(1127.01048 * std::log(1 + 1000.0 / 700) / sp) - 1;
  CHECK(fb[50].argmax().item<int64_t>() == want);
  // The FBank with the MFCC's bands is its log mel energies: their orthonormal DCT-II,
  // c_k = sqrt(2/B) sum_j fb_j cos(pi k (j + 1/2) / B), gives the (unliftered) cepstra.
  audio::MfccConfig plain;
  plain.lifter = 0;
  plain.deltas = false;
  plain.energy = false;
  audio::FbankConfig same;
  same.spectral = plain.spectral;
  same.bands = plain.mel_bands;
  torch::Tensor ceps = audio::mfcc(x, 16000, 100, plain).to(torch::kFloat64);
  torch::Tensor logmel = audio::log_fbank(x, 16000, 100, same).to(torch::kFloat64);
  REQUIRE(ceps.sizes() == std::vector<int64_t>{100, plain.order});
  REQUIRE(logmel.sizes() == std::vector<int64_t>{100, plain.mel_bands});
  const int64_t B = plain.mel_bands;
  auto la = logmel.accessor<double, 2>();
  auto ca = ceps.accessor<double, 2>();
  double worst = 0;
  for (int64_t f = 0; f < 100; ++f)
    for (int64_t k = 1; k <= plain.order; ++k) {
      double s = 0;
      for (int64_t j = 0; j < B; ++j) s += la[f][j] * std::cos(M_PI * k * (j + 0.5) / B);
      worst = std::max(worst, std::abs(std::sqrt(2.0 / B) * s - ca[f][k - 1]));
    }
  CHECK(worst < 1e-3);
}

TEST_CASE("MFCC and FBank configs are strict", "[audio][mfcc]") {
  auto node = core::ConfigNode::load_string("mfcc:\n  mel_bands: 26\n  window_ms: 100\n", "t.yaml");
  auto c = audio::MfccConfig::from_config(node.child("mfcc"));
  CHECK(c.mel_bands == 26);
  CHECK(c.spectral.window_ms == 100);
  auto bad = core::ConfigNode::load_string("mfcc:\n  mel_band: 26\n", "t.yaml");
  try {
    audio::MfccConfig::from_config(bad.child("mfcc"));
    FAIL("unknown key accepted");
  } catch (const ConfigError& e) {
    CHECK(std::string(e.what()).find("mfcc.mel_band") != std::string::npos);
  }
  auto bad2 = core::ConfigNode::load_string("fbank:\n  bands: 0\n", "t.yaml");
  CHECK_THROWS_AS(audio::FbankConfig::from_config(bad2.child("fbank")), ConfigError);
  auto bad3 = core::ConfigNode::load_string("mfcc:\n  fft_length: 300\n", "t.yaml");
  CHECK_THROWS_AS(audio::MfccConfig::from_config(bad3.child("mfcc")), ConfigError);
}
