// The exported TorchScript module against the plain C++ pipeline and closed forms.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "common/reference_tools.h"
#include "export/test_specs.h"
#include "libmotion/audio/framing.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/core/version.h"
#include "libmotion/export/model.h"

using namespace motion;
using exporting::Layer;
using exporting::PipelineSpec;
using exporting::Stage;

namespace {

std::string scratch(const std::string& name) {
  auto dir = ::motion::testing::scratch_path("export_test");
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

torch::Tensor run_module(torch::jit::Module& m, const torch::Tensor& x) {
  torch::NoGradGuard g;
  return m.forward({x}).toTensor();
}

double max_diff(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

// A spec with only framing, for checking the framing stage alone.
PipelineSpec framing_only(int64_t window, int64_t hop, double sr, double fps) {
  PipelineSpec s;
  s.sample_rate = sr;
  s.fps = fps;
  s.stages.push_back(Stage::framing(window, hop));
  return s;
}

}  // namespace

TEST_CASE("framing: frame t holds samples [t*hop - W/2, t*hop - W/2 + W), zeros outside", "[export]") {
  for (int64_t n : {40, 79, 80, 1000, 1001, 4037}) {
    PipelineSpec spec = framing_only(100, 40, 4000, 100);
    torch::jit::Module m = exporting::build_module(spec);
    torch::Tensor x = torch::arange(1, n + 1, torch::kFloat32);  // sample i holds i + 1
    torch::Tensor f = run_module(m, x);
    const int64_t t_len = n / 40;  // floor(n * 100 / 4000)
    REQUIRE(f.size(0) == t_len);
    REQUIRE(f.size(1) == 100);
    for (int64_t t = 0; t < t_len; ++t)
      for (int64_t j = 0; j < 100; ++j) {
        const int64_t i = 40 * t - 50 + j;
        const float expect = (i >= 0 && i < n) ? static_cast<float>(i + 1) : 0.f;
        REQUIRE(f[t][j].item<float>() == expect);
      }
    REQUIRE(max_diff(f, exporting::run_reference(spec, x)) == 0);
  }
  // Ch. 5 framing: 500-sample windows at 20 fps (hop 200).
  PipelineSpec spec5 = framing_only(500, 200, 4000, 20);
  torch::jit::Module m5 = exporting::build_module(spec5);
  torch::Tensor x = test::test_waveform(4321);
  torch::Tensor f = run_module(m5, x);
  REQUIRE(f.size(0) == 21);
  REQUIRE(max_diff(f, exporting::run_reference(spec5, x)) == 0);
  REQUIRE(f[3][250].item<float>() == x[600].item<float>());
}

TEST_CASE("framing: the module's frames equal audio::frame_signal (count, centring, edges)", "[export]") {
  // The frames the recipes train on come from libmotion/audio (audio::frame_signal); the
  // exported module frames inside the graph. They must agree exactly, including the frame
  // count rule T = floor(n * fps / sr + 1e-6), even and odd windows, and the zero padding
  // at both ends (lengths just below / at / above a multiple of the hop, shorter than W).
  struct Case { int64_t window; double sr, fps; };
  for (const Case c : {Case{100, 4000, 100}, Case{101, 4000, 100}, Case{500, 4000, 20},
                       Case{64, 16000, 50}, Case{7, 1000, 100}}) {
    const auto hop = static_cast<int64_t>(c.sr / c.fps);
    torch::jit::Module m = exporting::build_module(framing_only(c.window, hop, c.sr, c.fps));
    for (int64_t n : {hop, hop + 1, 2 * hop - 1, 3 * hop, c.window / 2, c.window + 3, 10 * hop + 7, 4037 * hop / 40}) {
      if (n < hop) continue;  // below one frame: the module refuses (tested with Model below)
      torch::Tensor x = test::test_waveform(n, c.sr, 3);
      torch::Tensor got = run_module(m, x);
      torch::Tensor want = audio::frame_signal(x, c.sr, c.fps, c.window);
      INFO("W " << c.window << " sr " << c.sr << " fps " << c.fps << " n " << n);
      REQUIRE(audio::frame_count(n, c.sr, c.fps) == want.size(0));
      REQUIRE(got.sizes() == want.sizes());
      REQUIRE(max_diff(got, want) == 0);
    }
  }
}

TEST_CASE("framing rejects a hop that is not sample_rate / fps", "[export]") {
  REQUIRE_THROWS_AS(exporting::build_module(framing_only(100, 41, 4000, 100)), ShapeError);
  REQUIRE_THROWS_AS(exporting::build_module(framing_only(100, 40, 4000, 99)), ShapeError);
}

TEST_CASE("context stacking and normalisation against closed forms", "[export]") {
  PipelineSpec spec = framing_only(4, 2, 20, 10);
  spec.stages.push_back(Stage::context(2, 1));
  torch::jit::Module m = exporting::build_module(spec);
  torch::Tensor x = torch::randn({23});
  torch::Tensor frames = exporting::run_reference(framing_only(4, 2, 20, 10), x);  // [11, 4]
  torch::Tensor y = run_module(m, x);
  REQUIRE(y.size(0) == 11);
  REQUIRE(y.size(1) == 16);
  for (int64_t t = 0; t < 11; ++t)
    for (int64_t j = 0; j < 4; ++j) {
      const int64_t u = std::clamp<int64_t>(t - 2 + j, 0, 10);
      REQUIRE(max_diff(y[t].slice(0, 4 * j, 4 * j + 4), frames[u]) == 0);
    }
  // Zero padding.
  spec.stages.back() = Stage::context(1, 2, true);
  torch::jit::Module mz = exporting::build_module(spec);
  torch::Tensor z = run_module(mz, x);
  REQUIRE(z[0].slice(0, 0, 4).abs().sum().item<double>() == 0);
  REQUIRE(z[10].slice(0, 8, 16).abs().sum().item<double>() == 0);
  REQUIRE(max_diff(z[10].slice(0, 0, 8), torch::cat({frames[9], frames[10]})) == 0);

  // Normalise then de-normalise with the same statistics is the identity; one alone is the formula.
  PipelineSpec sn = framing_only(4, 2, 20, 10);
  torch::Tensor mean = torch::randn({4}), sd = torch::rand({4}) + 0.5;
  sn.stages.push_back(Stage::normalize(mean, sd));
  torch::jit::Module mn = exporting::build_module(sn);
  REQUIRE(max_diff(run_module(mn, x), (frames - mean) / sd) < 1e-6);
  sn.stages.push_back(Stage::denormalize(mean, sd));
  torch::jit::Module mnd = exporting::build_module(sn);
  REQUIRE(max_diff(run_module(mnd, x), frames) < 1e-5);
}

TEST_CASE("window filter: an identity network overlap-adds back to the input", "[export]") {
  for (int64_t n_frames : {7, 50, 51, 75, 76, 130}) {
    PipelineSpec spec = framing_only(2, 1, 100, 100);
    const int64_t nw = 10, hop = 5, d = 2;
    // Random positive weights: the weighted average of identical copies is the input itself.
    spec.stages.push_back(Stage::window_filter(
        nw, hop, {Layer::dense(torch::eye(nw * d), torch::zeros({nw * d}), "identity")}, torch::rand({nw}) + 0.1));
    torch::jit::Module m = exporting::build_module(spec);
    torch::Tensor x = torch::randn({n_frames});
    torch::Tensor frames = exporting::run_reference(framing_only(2, 1, 100, 100), x);
    REQUIRE(max_diff(run_module(m, x), frames) < 1e-6);
  }
}

TEST_CASE("window filter: a scaling network with two overlapping windows, by hand", "[export]") {
  // N = 4, hop 2, D = 1; the network multiplies window k's values by 2, weights w = (1, 2, 3, 4).
  // T = 6 frames -> windows start at 0, 2 (padded: 1 + ceil((6 - 4) / 2) = 2 windows).
  PipelineSpec spec = framing_only(1, 1, 10, 10);
  torch::Tensor w = torch::tensor({1.f, 2.f, 3.f, 4.f});
  spec.stages.push_back(Stage::window_filter(4, 2, {Layer::dense(torch::eye(4) * 2, torch::tensor({0.f, 0.f, 0.f, 1.f}), "identity")}, w));
  torch::jit::Module m = exporting::build_module(spec);
  torch::Tensor x = torch::tensor({1.f, 2.f, 3.f, 4.f, 5.f, 6.f});
  // window 0 -> (2, 4, 6, 9); window 1 over frames 2..5 -> (6, 8, 10, 13)
  // y0 = 2, y1 = 4, y2 = (3*6 + 1*6)/4 = 6, y3 = (4*9 + 2*8)/6 = 52/6, y4 = 10, y5 = 13
  torch::Tensor expect = torch::tensor({2.f, 4.f, 6.f, 52.f / 6.f, 10.f, 13.f}).unsqueeze(1);
  REQUIRE(max_diff(run_module(m, x), expect) < 1e-6);
  REQUIRE(max_diff(exporting::run_reference(spec, x), expect) < 1e-6);
}

TEST_CASE("LSTM layer: torch.lstm in the module equals torch::nn::LSTM and the cell loop", "[export]") {
  torch::manual_seed(3);
  PipelineSpec spec = framing_only(5, 5, 100, 20);
  Layer l = test::random_lstm(5, 7);
  spec.stages.push_back(Stage::network({l}));
  torch::jit::Module m = exporting::build_module(spec);
  torch::Tensor x = torch::randn({5 * 40});
  torch::Tensor y = run_module(m, x);
  torch::nn::LSTM ref(torch::nn::LSTMOptions(5, 7));
  {
    torch::NoGradGuard g;
    ref->named_parameters()["weight_ih_l0"].copy_(l.w_ih);
    ref->named_parameters()["weight_hh_l0"].copy_(l.w_hh);
    ref->named_parameters()["bias_ih_l0"].copy_(l.b_ih);
    ref->named_parameters()["bias_hh_l0"].copy_(l.b_hh);
  }
  torch::Tensor frames = exporting::run_reference(framing_only(5, 5, 100, 20), x);
  torch::Tensor expect = std::get<0>(ref->forward(frames.unsqueeze(1))).squeeze(1).detach();
  REQUIRE(max_diff(y, expect) < 1e-5);
  REQUIRE(max_diff(exporting::run_reference(spec, x), expect) < 1e-5);
}

TEST_CASE("whole pipelines: TorchScript equals the C++ pipeline to 1e-5", "[export]") {
  torch::manual_seed(11);
  for (bool lstm : {false, true}) {
    PipelineSpec spec = test::small_spec(lstm);
    torch::jit::Module m = exporting::build_module(spec);
    for (int64_t n : {40, 1999, 4000, 12345}) {
      torch::Tensor x = test::test_waveform(n);
      torch::Tensor a = run_module(m, x), b = exporting::run_reference(spec, x);
      REQUIRE(a.size(0) == n / 40);
      REQUIRE(a.size(1) == 3);
      REQUIRE(max_diff(a, b) < 1e-5);
    }
  }
}

TEST_CASE("save and load with meta.json; bad files are clear errors", "[export]") {
  torch::manual_seed(5);
  PipelineSpec spec = test::small_spec(true);
  const std::string path = scratch("model.pt");
  exporting::export_model(spec, path);
  exporting::Model model = exporting::Model::load(path);
  REQUIRE(model.sample_rate() == 4000);
  REQUIRE(model.fps() == 100);
  REQUIRE(model.channels() == std::vector<std::string>{"rx", "ry", "rz"});
  REQUIRE(model.representation() == "rotvec");
  REQUIRE(model.meta()["libmotion"] == motion::kVersion);
  REQUIRE(model.meta()["latency_frames"] == 25 + 49);
  REQUIRE(model.meta()["latency_s"].get<double>() == Approx(0.74 + 50.0 / 4000));
  torch::Tensor x = test::test_waveform(5000);
  REQUIRE(max_diff(model.forward(x), exporting::run_reference(spec, x)) < 1e-5);

  // Too short: fewer samples than one hop.
  REQUIRE_THROWS_WITH(model.forward(torch::zeros({39})), Catch::Contains("too short") && Catch::Contains("model.pt"));
  REQUIRE_THROWS_AS(model.forward(torch::zeros({0})), ShapeError);
  REQUIRE_THROWS_AS(model.forward(torch::zeros({2, 100})), ShapeError);

  // Not a model.
  const std::string junk = scratch("junk.pt");
  std::ofstream(junk) << "not a zip archive\n";
  REQUIRE_THROWS_WITH(exporting::Model::load(junk), Catch::Contains("junk.pt") && Catch::Contains("not a TorchScript"));
  REQUIRE_THROWS_WITH(exporting::Model::load(scratch("missing.pt")), Catch::Contains("missing.pt"));

  // A TorchScript file without meta.json.
  torch::jit::Module bare = exporting::build_module(spec);
  const std::string bare_path = scratch("bare.pt");
  bare.save(bare_path);
  REQUIRE_THROWS_WITH(exporting::Model::load(bare_path), Catch::Contains("no meta.json"));

  // Unknown format version, and a wrong format name.
  nlohmann::json meta = exporting::make_meta(spec);
  meta["format_version"] = 99;
  const std::string v99 = scratch("v99.pt");
  bare.save(v99, {{"meta.json", meta.dump()}});
  REQUIRE_THROWS_WITH(exporting::Model::load(v99), Catch::Contains("unknown format_version 99"));
  meta = exporting::make_meta(spec);
  meta.erase("sample_rate");
  bare.save(v99, {{"meta.json", meta.dump()}});
  REQUIRE_THROWS_WITH(exporting::Model::load(v99), Catch::Contains("sample_rate"));
  bare.save(v99, {{"meta.json", "{not json"}});
  REQUIRE_THROWS_WITH(exporting::Model::load(v99), Catch::Contains("not valid JSON"));
}

TEST_CASE("spec validation names the stage", "[export]") {
  PipelineSpec spec = test::small_spec(false);
  spec.stages[2].layers[0].weight = torch::randn({24, 99});
  REQUIRE_THROWS_WITH(spec.validate(), Catch::Contains("stage 2") && Catch::Contains("encoder"));
  spec = test::small_spec(false);
  spec.stages[6].layers.back() = test::random_dense(20, 149, "identity");
  REQUIRE_THROWS_WITH(spec.validate(), Catch::Contains("postfilter"));
  spec = test::small_spec(false);
  spec.stages[2].layers[0].activation = "swish";
  REQUIRE_THROWS_WITH(spec.validate(), Catch::Contains("swish"));
}

TEST_CASE("Python torch.jit.load gives the C++ output to 1e-5", "[export][python]") {
  torch::manual_seed(8);
  for (bool lstm : {false, true}) {
    PipelineSpec spec = test::small_spec(lstm);
    const std::string tag = lstm ? "lstm" : "fnn";
    const std::string path = scratch("py_" + tag + ".pt"), wave = scratch("py_" + tag + "_wave.npy"),
                      expect = scratch("py_" + tag + "_expect.npy");
    exporting::export_model(spec, path);
    torch::Tensor x = test::test_waveform(6543, 4000, 4);
    core::write_npy(wave, x);
    core::write_npy(expect, exporting::run_reference(spec, x).to(torch::kFloat64));
    const std::string script =
        (std::filesystem::path(MOTION_TEST_FIXTURES_DIR).parent_path() / "export" / "check_torchscript.py").string();
    const std::string cmd = std::string(MOTION_PYTHON) + " " + script + " " + path + " " + wave + " " + expect +
                            " > " + scratch("py_" + tag + ".log") + " 2>&1";
    const int status = std::system(cmd.c_str());
    const std::string log = core::read_file(scratch("py_" + tag + ".log"));
    // check_torchscript.py exits 3 when numpy or torch cannot be imported.
    if (WIFEXITED(status) && WEXITSTATUS(status) == 3 &&
        !motion::test::require_tool(false, "python3-torch (" + std::string(MOTION_PYTHON) + "): " + log))
      return;
    INFO(log);
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
  }
}
