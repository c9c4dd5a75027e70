// int8 models (docs/export.md "int8 models"): the file against the int8 pipeline emulated in
// plain C++ (double precision), against the float pipeline, streaming against batch, Python
// against C++, and the errors.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <unistd.h>

#include "common/reference_tools.h"
#include "common/scratch_dir.h"
#include "export/test_specs.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/model.h"
#include "libmotion/export/stream.h"

using namespace motion;
using exporting::Int8Options;
using exporting::Model;
using exporting::PipelineSpec;

namespace {

std::string scratch(const std::string& name) {
  auto dir = ::motion::testing::scratch_path("int8_test");
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

double max_diff(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

// A small M-like (or MR-like) pipeline with tanh hidden layers (the thesis's activation), its
// encoder, regressor and post-filter networks int8, calibrated on 8 s of test signal.
PipelineSpec tanh_spec(bool lstm) {
  PipelineSpec spec = test::small_spec(lstm);
  for (auto& s : spec.stages)
    for (size_t j = 0; j + 1 < s.layers.size(); ++j)
      if (s.layers[j].kind == exporting::Layer::Kind::kDense) s.layers[j].activation = "tanh";
  return spec;
}

Int8Options all_networks() {
  Int8Options o;
  o.stages = {"encoder", "regressor", "postfilter"};
  o.calibration = test::test_waveform(32000, 4000, 77);
  return o;
}

}  // namespace

TEST_CASE("int8: the file computes the emulated int8 pipeline; ranges, meta.json, packed weights", "[export][int8]") {
  torch::manual_seed(41);
  for (bool lstm : {false, true}) {
    INFO("lstm " << lstm);
    const PipelineSpec fp32 = tanh_spec(lstm);
    const PipelineSpec q = exporting::quantize_int8(fp32, all_networks());
    const std::string path = scratch(lstm ? "mr8.pt" : "m8.pt");
    exporting::export_model(q, path);
    const Model model = Model::load(path);

    // The regressor's first dense layer sees the stacked embedding: its range is the 0.1 and
    // 99.9 % points of the stacked embedding's values over the calibration signal (the
    // default range_quantile), here from torch::quantile on the pipeline cut after the
    // stacking; with range_quantile 0, the minimum and maximum of the normalised embedding
    // (stacking with edge frames adds no value), from the pipeline cut after the embedding.
    PipelineSpec head = fp32;
    head.stages.resize(4);  // framing, input, encoder, embedding
    head.channels.clear();
    const torch::Tensor emb = exporting::run_reference(head, all_networks().calibration);
    const auto& reg = q.stages[5].layers;
    const size_t first = lstm ? 1 : 0;  // MR: the dense layer after the LSTM
    if (!lstm) {
      REQUIRE(reg[0].int8);
      PipelineSpec stacked = fp32;
      stacked.stages.resize(5);  // ... and the context stacking
      stacked.channels.clear();
      const torch::Tensor in = exporting::run_reference(stacked, all_networks().calibration).flatten().to(torch::kFloat64);
      REQUIRE(in.numel() < (int64_t{1} << 24));
      REQUIRE(reg[0].input_lo == Approx(torch::quantile(in, 0.001).item<double>()).margin(1e-6));
      REQUIRE(reg[0].input_hi == Approx(torch::quantile(in, 0.999).item<double>()).margin(1e-6));
      REQUIRE(reg[0].input_hi - reg[0].input_lo < (emb.max() - emb.min()).item<double>());
      Int8Options o = all_networks();
      o.range_quantile = 0;
      const auto& r0 = exporting::quantize_int8(fp32, o).stages[5].layers;
      REQUIRE(r0[0].input_lo == Approx(emb.min().item<double>()).margin(1e-6));
      REQUIRE(r0[0].input_hi == Approx(emb.max().item<double>()).margin(1e-6));
      o.range_quantile = 0.5;
      REQUIRE_THROWS_WITH(exporting::quantize_int8(fp32, o), Catch::Contains("range quantile"));
    } else {
      REQUIRE_FALSE(reg[0].int8);  // the LSTM stays float
      REQUIRE(reg[1].int8);
      REQUIRE(reg[1].input_lo == -1.0);  // o * tanh(c)
      REQUIRE(reg[1].input_hi == 1.0);
    }
    if (!lstm) {
      REQUIRE(reg[1].int8);
      REQUIRE(reg[1].input_lo == -1.0);  // after tanh
      REQUIRE(reg[1].input_hi == 1.0);
    }
    REQUIRE_FALSE(reg.back().int8);  // the output layer stays float

    const nlohmann::json& meta = model.meta();
    REQUIRE(meta["format_version"] == 2);
    REQUIRE(meta["quantization"]["engine"] == "onednn");
    REQUIRE(meta["stages"][5]["layers"][first]["int8"] == true);
    REQUIRE(meta["stages"][6]["layers"][0]["int8"] == true);
    const torch::jit::Module stage5 = model.module().attr("stage5").toModule();
    REQUIRE(stage5.hasattr("l" + std::to_string(first) + "_packed"));
    REQUIRE_FALSE(stage5.hasattr("l" + std::to_string(first) + "_weight"));

    const torch::Tensor x = test::test_waveform(9000, 4000, 5);
    const torch::Tensor got = model.forward(x);
    const torch::Tensor emulated = exporting::run_reference(q, x);
    const torch::Tensor ref32 = exporting::run_reference(fp32, x);
    const double d_emu = max_diff(got, emulated), d_fp32 = max_diff(got, ref32);
    const double scale = ref32.abs().max().item<double>();
    // The op may round an input that lies within an ulp of a grid tie the other way than the
    // emulation (one grid step on one input): all but a few outputs agree to 1e-5.
    const double off = ((got - emulated).abs() > 1e-5).to(torch::kFloat64).mean().item<double>();
    INFO("max |int8 file - emulation| " << d_emu << " (share above 1e-5: " << off << "), max |int8 file - fp32| "
                                        << d_fp32 << ", max |fp32| " << scale);
    REQUIRE(off <= 0.01);
    REQUIRE(d_emu < 1e-4 + 1e-3 * scale);
    // Really quantized, and near fp32 (here 7 % of the largest output with all three networks
    // int8; the emulation above is the exact check).
    REQUIRE(d_fp32 > 1e-5);
    REQUIRE(d_fp32 < 0.1 * scale);
  }
}

TEST_CASE("int8: streaming equals batch row by row (the layers' ranges are fixed)", "[export][int8][stream]") {
  torch::manual_seed(42);
  for (bool lstm : {false, true}) {
    const Model model = Model::load([&] {
      const std::string p = scratch(lstm ? "s_mr8.pt" : "s_m8.pt");
      exporting::export_model(exporting::quantize_int8(tanh_spec(lstm), all_networks()), p);
      return p;
    }());
    const int64_t n = 5217;
    const torch::Tensor x = test::test_waveform(n, 4000, 31);
    const torch::Tensor batch = model.forward(x);
    REQUIRE((batch.slice(0, 1) - batch.slice(0, 0, -1)).abs().amax(1).min().item<double>() > 1e-4);
    for (int64_t chunk : {1, 40, 160, 400}) {
      for (bool fixed : {false, true}) {
        INFO("lstm " << lstm << ", chunk " << chunk << ", fixed " << fixed);
        exporting::Streamer s(model, exporting::StreamOptions{fixed});
        std::vector<torch::Tensor> parts;
        for (int64_t pos = 0; pos < n; pos += chunk) {
          torch::Tensor y = s.push(x.slice(0, pos, std::min(pos + chunk, n)));
          const int64_t k = y.size(0), last = s.frames_out();
          if (k > 0) REQUIRE(max_diff(y, batch.slice(0, last - k, last)) < 1e-5);
          parts.push_back(y);
        }
        parts.push_back(s.finish());
        REQUIRE(max_diff(torch::cat(parts), batch) < 1e-5);
      }
    }
  }
}

TEST_CASE("int8: errors name the engine, the stage or what is missing", "[export][int8]") {
  torch::manual_seed(43);
  const PipelineSpec fp32 = tanh_spec(false);
  Int8Options o = all_networks();
  // Unknown stage, a stage without a network, and a range without calibration.
  o.stages = {"regresor"};
  REQUIRE_THROWS_WITH(exporting::quantize_int8(fp32, o), Catch::Contains("regresor") && Catch::Contains("regressor"));
  o.stages = {"context"};
  REQUIRE_THROWS_WITH(exporting::quantize_int8(fp32, o), Catch::Contains("no network"));
  o = all_networks();
  o.calibration = torch::Tensor();
  REQUIRE_THROWS_WITH(exporting::quantize_int8(fp32, o), Catch::Contains("calibration") && Catch::Contains("encoder"));
  // The regressor's first layer takes the stacked embedding: it needs the calibration too.
  o.stages = {"regressor"};
  REQUIRE_THROWS_WITH(exporting::quantize_int8(fp32, o), Catch::Contains("regressor") && Catch::Contains("layer 0"));

  const PipelineSpec q = exporting::quantize_int8(fp32, all_networks());
  torch::jit::Module module = exporting::build_module(q);
  nlohmann::json meta = exporting::make_meta(q);
  const std::string good = scratch("e_good.pt");
  module.save(good, {{"meta.json", meta.dump()}});
  REQUIRE_NOTHROW(Model::load(good));
  // A model quantized for an engine this LibTorch lacks (Debian's has no fbgemm).
  meta["quantization"]["engine"] = "fbgemm";
  const std::string fb = scratch("e_fbgemm.pt");
  module.save(fb, {{"meta.json", meta.dump()}});
  REQUIRE_THROWS_WITH(Model::load(fb), Catch::Contains("e_fbgemm.pt") && Catch::Contains("'fbgemm' engine") &&
                                           Catch::Contains("lacks") && Catch::Contains("onednn"));
  // A model quantized for another engine that this LibTorch has.
  meta["quantization"]["engine"] = "qnnpack";
  const std::string qn = scratch("e_qnnpack.pt");
  module.save(qn, {{"meta.json", meta.dump()}});
  REQUIRE_THROWS_WITH(Model::load(qn), Catch::Contains("e_qnnpack.pt") && Catch::Contains("'qnnpack' engine") &&
                                           Catch::Contains("onednn"));
  // Version 2 without the engine; a version-1 file claiming quantization.
  meta.erase("quantization");
  module.save(qn, {{"meta.json", meta.dump()}});
  REQUIRE_THROWS_WITH(Model::load(qn), Catch::Contains("quantization.engine"));
  meta = exporting::make_meta(q);
  meta["format_version"] = 1;
  module.save(qn, {{"meta.json", meta.dump()}});
  REQUIRE_THROWS_WITH(Model::load(qn), Catch::Contains("format_version 1"));
  // Loading selects the engine only while the file loads.
  const at::QEngine before = at::globalContext().qEngine();
  at::globalContext().setQEngine(at::QEngine::QNNPACK);
  const Model m = Model::load(good);
  REQUIRE(at::globalContext().qEngine() == at::QEngine::QNNPACK);
  at::globalContext().setQEngine(before);
  const torch::Tensor x = test::test_waveform(6000, 4000, 9);
  REQUIRE(max_diff(m.forward(x), exporting::run_reference(q, x)) < 1e-5);
}

TEST_CASE("int8: Python torch.jit.load gives the C++ output to 1e-5", "[export][int8][python]") {
  torch::manual_seed(44);
  for (bool lstm : {false, true}) {
    const std::string tag = lstm ? "mr8" : "m8";
    const std::string path = scratch("py_" + tag + ".pt"), wave = scratch("py_" + tag + "_wave.npy"),
                      expect = scratch("py_" + tag + "_expect.npy");
    exporting::export_model(exporting::quantize_int8(tanh_spec(lstm), all_networks()), path);
    const torch::Tensor x = test::test_waveform(6543, 4000, 4);
    core::write_npy(wave, x);
    core::write_npy(expect, Model::load(path).forward(x).to(torch::kFloat64));
    const std::string script =
        (std::filesystem::path(MOTION_TEST_FIXTURES_DIR).parent_path() / "export" / "check_torchscript.py").string();
    const std::string log = scratch("py_" + tag + ".log");
    const std::string cmd = std::string(MOTION_PYTHON) + " " + script + " " + path + " " + wave + " " + expect + " > " + log + " 2>&1";
    const int status = std::system(cmd.c_str());
    const std::string text = core::read_file(log);
    // check_torchscript.py exits 3 when numpy or torch cannot be imported: a failure, or a skip
    // with MOTION_ALLOW_SKIP=1 (common/reference_tools.h), never a pass.
    if (WIFEXITED(status) && WEXITSTATUS(status) == 3 &&
        !motion::test::require_tool(false, "python3-torch (" + std::string(MOTION_PYTHON) + "): " + text))
      return;
    INFO(text);
    REQUIRE(WIFEXITED(status));
    REQUIRE(WEXITSTATUS(status) == 0);
    REQUIRE_THAT(text, Catch::Contains("engine onednn"));
  }
}
