// A run directory of trained libmotion networks exported to one file, against the networks
// themselves run the way the recipes run them (audio::wave_features, nn modules, the training
// data layout, nn::AutoencoderFilter), and the errors for incomplete run directories.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <fstream>
#include <map>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "common/npy_literal.h"
#include "export/test_specs.h"
#include "libmotion/audio/wave.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/recording.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/skeleton.h"
#include "libmotion/export/stream.h"
#include "libmotion/export/synthesis.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/dataset.h"
#include "libmotion/train/trainer.h"

using namespace motion;
namespace fs = std::filesystem;
namespace ex = ::motion::exporting;

namespace {

std::string scratch_dir(const std::string& name) {
  auto dir = ::motion::testing::scratch_path("from_run_test") / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

core::Normalizer random_norm(int64_t d, double scale) {
  auto mean = torch::randn({d}, torch::kFloat64) * scale;
  return core::Normalizer(mean, torch::rand({d}, torch::kFloat64) * scale + 0.5 * scale);
}

// Every frame of x through `net` with the training data layout (context frames clamped at the
// ends), as nn::run_sequence does.
torch::Tensor per_frame(nn::NetworkImpl& net, const torch::Tensor& x) {
  torch::NoGradGuard g;
  const int64_t t = x.size(0);
  auto recs = std::make_shared<std::vector<data::Recording>>(1);
  auto& r = recs->front();
  r.subject = "run";
  r.id = "frames";
  r.fps = 100;
  r.features = x.to(torch::kFloat);
  r.motion = torch::zeros({t, 1});
  r.speaking = r.valid = torch::ones({t}, torch::kBool);
  r.motion_channels = {"m"};
  nn::DataLayout layout = net.layout();
  layout.target_before = layout.target_after = 0;
  layout.target_is_input = false;
  layout.sequence_length = 0;
  train::LayoutOptions every;
  every.speaking_only = every.valid_only = false;
  train::LayoutDataset all(recs, {{0, 0, t}}, layout, every);
  REQUIRE(all.size() == t);
  return net.predict(all.get(torch::arange(t, torch::kLong)).input);
}

// Saves each network as training saves it (dir/<folder>/model.pt) and puts it in eval mode.
void save_networks(const std::string& dir,
                   const std::vector<std::pair<std::shared_ptr<nn::NetworkImpl>, std::string>>& nets) {
  for (const auto& [net, sub] : nets) {
    fs::create_directories(dir + "/" + sub);
    nn::save_weights(*net, dir + "/" + sub + "/model.pt");
    net->eval();
  }
}

struct TinyRun {
  std::string dir;
  ex::RunManifest manifest;
  std::shared_ptr<nn::NetworkImpl> encoder, regressor, postfilter;
  core::Normalizer wave, embedding, motion;
};

// A run directory with small randomly initialised networks (the recipes' architectures with
// smaller sizes), weights saved as training saves them.
TinyRun make_run(const std::string& name, bool recurrent) {
  TinyRun r;
  r.dir = scratch_dir(name);
  auto& m = r.manifest;
  m.encoder_dir = "cccae6";
  m.regressor_dir = recurrent ? "MR_CCCAE" : "M_CCCAE";
  m.postfilter_dir = "postfilter";
  m.encoder_model = core::ConfigNode::load_string(
      "{type: cccae, input_dim: 100, hidden: [16], bottleneck: 6, activation: tanh, "
      "bottleneck_activation: linear, alpha: 1.0}", "encoder");
  m.regressor_model = core::ConfigNode::load_string(
      recurrent ? "{type: regressor, feature_dim: 6, context: 3, output_dim: 3, hidden: [lstm12, 8], activation: tanh}"
                : "{type: regressor, feature_dim: 6, context: 3, output_dim: 3, hidden: [12, 8], activation: relu}",
      "regressor");
  m.postfilter_model = core::ConfigNode::load_string(
      "{type: postfilter, window: 10, hop: 5, dim: 3, hidden: [16], bottleneck: 8, activation: tanh}", "postfilter");
  m.info = {{"subject", "A"}, {"seed", 7}};
  torch::manual_seed(recurrent ? 11 : 10);
  r.encoder = nn::build_network(m.encoder_model);
  r.regressor = nn::build_network(m.regressor_model);
  r.postfilter = nn::build_network(m.postfilter_model);
  save_networks(r.dir, {{r.encoder, m.encoder_dir}, {r.regressor, m.regressor_dir}, {r.postfilter, m.postfilter_dir}});
  r.wave = random_norm(100, 0.2);
  r.embedding = random_norm(6, 1.0);
  r.motion = random_norm(3, 0.3);
  ex::write_run_manifest(r.dir, m, r.wave, r.embedding, r.motion);
  return r;
}

}  // namespace

TEST_CASE("export --run: the exported file equals the trained networks run as in training", "[export][run]") {
  for (bool recurrent : {false, true}) {
    INFO((recurrent ? "MR (LSTM) regressor" : "M (FNN) regressor"));
    TinyRun r = make_run(recurrent ? "mr" : "m", recurrent);
    const std::string out = r.dir + "/../" + (recurrent ? "mr.pt" : "m.pt");
    const auto j = ex::export_run(r.dir, out);
    REQUIRE(j["max_abs_diff_vs_reference"].get<double>() < 1e-5);
    const ex::Model model = ex::Model::load(out);
    REQUIRE(model.sample_rate() == 4000);
    REQUIRE(model.fps() == 100);
    REQUIRE(model.channels() == std::vector<std::string>{"rx", "ry", "rz"});
    REQUIRE(model.meta()["info"]["subject"] == "A");
    REQUIRE(model.meta()["info"]["seed"] == 7);
    // Latency: context 3 + post-filter (10 - 1) frames + half a 100-sample window.
    REQUIRE(model.meta()["latency_frames"] == 12);

    // The same audio through libmotion's training-side path.
    torch::Tensor wave = test::test_waveform(4000 * 3 + 17, 4000, 5);
    torch::NoGradGuard g;
    torch::Tensor x = r.wave.apply(audio::wave_features(wave, 4000, 100), torch::kFloat32);
    torch::Tensor e = r.embedding.apply(per_frame(*r.encoder, x), torch::kFloat32);
    torch::Tensor y;
    if (!recurrent) {
      y = per_frame(*r.regressor, e);
    } else {
      // Context +-3 with clamped edges (closed form), then the LSTM over the whole sequence.
      const int64_t t = e.size(0);
      std::vector<torch::Tensor> cols;
      for (int64_t o = -3; o <= 3; ++o) cols.push_back(e.index_select(0, (torch::arange(t) + o).clamp(0, t - 1)));
      y = std::dynamic_pointer_cast<nn::RegressorImpl>(r.regressor)->forward(torch::cat(cols, 1).unsqueeze(0)).squeeze(0);
    }
    nn::AutoencoderFilter pf(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(r.postfilter));
    torch::Tensor want = r.motion.invert(pf.apply(y), torch::kFloat32);
    torch::Tensor got = model.forward(wave);
    REQUIRE(got.sizes() == want.sizes());
    REQUIRE(got.size(0) == 300);
    const double diff = (got - want).abs().max().item<double>();
    INFO("max |exported - networks| = " << diff);
    REQUIRE(diff < 1e-5);
  }
}

TEST_CASE("export --run: a run directory that lacks a piece is a clear error", "[export][run]") {
  TinyRun r = make_run("errors", false);
  const std::string out = r.dir + "/../bad.pt";
  auto expect_error = [&](const std::string& what) {
    REQUIRE_THROWS_WITH(ex::export_run(r.dir, out), Catch::Contains(what));
    REQUIRE(!fs::exists(out));
  };
  REQUIRE_THROWS_WITH(ex::export_run(r.dir + "/nowhere", out), Catch::Contains("nowhere"));
  const std::string manifest = r.dir + "/export.yaml";
  const std::string text = core::read_file(manifest);
  auto rewrite = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    REQUIRE(at != std::string::npos);
    t.replace(at, from.size(), to);
    std::ofstream(manifest) << t;
  };
  // Manifest problems: file, line and key.
  rewrite("format_version: 1", "format_version: 2");
  expect_error("unknown version 2");
  rewrite("fps: 100", "fps: 100\nfsp: 3");
  expect_error("fsp");
  rewrite("system: waveform_head", "system: body");
  expect_error("system");
  rewrite("type: postfilter", "type: regressor");
  expect_error("postfilter.model");
  std::ofstream(manifest) << text;
  // Missing files.
  fs::rename(r.dir + "/M_CCCAE/model.pt", r.dir + "/M_CCCAE/moved.pt");
  expect_error("M_CCCAE/model.pt");
  fs::rename(r.dir + "/M_CCCAE/moved.pt", r.dir + "/M_CCCAE/model.pt");
  fs::remove(r.dir + "/normalizers/embedding_std.npy");
  expect_error("embedding_std.npy");
  fs::remove(manifest);
  expect_error("no export.yaml");
  // Weights of another architecture.
  ex::write_run_manifest(r.dir, r.manifest, r.wave, r.embedding, r.motion);
  REQUIRE_NOTHROW(ex::read_run_manifest(r.dir));
  auto other = nn::build_network(core::ConfigNode::load_string(
      "{type: cccae, input_dim: 100, hidden: [20], bottleneck: 6}", "other"));
  nn::save_weights(*other, r.dir + "/cccae6/model.pt");
  expect_error("cccae6/model.pt");
}

namespace {

// Deterministic normaliser statistics of d dims (std > 0).
std::vector<double> ramp(int64_t d, double first, double step) {
  std::vector<double> v;
  for (int64_t i = 0; i < d; ++i) v.push_back(first + step * double(i));
  return v;
}

}  // namespace

TEST_CASE("export --run: a version-1 run directory laid down by hand loads and exports", "[export][run]") {
  // export.yaml and normalizers/<name>_{mean,std}.npy ([D] float64) written byte by byte in
  // the format of format_version 1, the weights as training saves them.
  const std::string dir = scratch_dir("literal");
  const std::string enc = "{type: cccae, input_dim: 100, hidden: [16], bottleneck: 6, activation: tanh, "
                          "bottleneck_activation: linear, alpha: 1.0}";
  const std::string reg = "{type: regressor, feature_dim: 6, context: 3, output_dim: 3, hidden: [12, 8], activation: relu}";
  const std::string pf = "{type: postfilter, window: 10, hop: 5, dim: 3, hidden: [16], bottleneck: 8, activation: tanh}";
  torch::manual_seed(12);
  save_networks(dir, {{nn::build_network(core::ConfigNode::load_string(enc, "e")), "cccae6"},
                      {nn::build_network(core::ConfigNode::load_string(reg, "r")), "M_CCCAE"},
                      {nn::build_network(core::ConfigNode::load_string(pf, "p")), "postfilter"}});
  std::ofstream(dir + "/export.yaml")
      << "# The trained system of this run directory for `motion export --run` (docs/export.md).\n"
         "format: libmotion-export-run\nformat_version: 1\nsystem: waveform_head\nsample_rate: 4000\nfps: 100\n"
         "channels: [rx, ry, rz]\nrepresentation: rotvec\n"
         "encoder: {dir: cccae6, model: " << enc << "}\n"
         "regressor: {dir: M_CCCAE, model: " << reg << "}\n"
         "postfilter: {dir: postfilter, model: " << pf << "}\n"
         "normalizers: {wave: normalizers/wave, embedding: normalizers/embedding, motion: normalizers/motion}\n"
         "info: {subject: A}\n";
  fs::create_directories(dir + "/normalizers");
  const std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> stats = {
      {"wave", {ramp(100, -0.25, 0.005), ramp(100, 0.1, 0.002)}},
      {"embedding", {ramp(6, -1.5, 0.5), ramp(6, 0.75, 0.125)}},
      {"motion", {{0.125, -0.5, 2.0}, {0.3, 0.0625, 1.5}}}};
  for (const auto& [name, ms] : stats) {
    const std::string shape = "(" + std::to_string(ms.first.size()) + ",)";
    test::write_npy_f8_literal(dir + "/normalizers/" + name + "_mean.npy", shape, ms.first);
    test::write_npy_f8_literal(dir + "/normalizers/" + name + "_std.npy", shape, ms.second);
  }
  const auto sys = ex::load_run(dir);
  const std::map<std::string, const core::Normalizer*> loaded = {
      {"wave", &sys.wave_norm}, {"embedding", &sys.embedding_norm}, {"motion", &sys.motion_norm}};
  for (const auto& [name, ms] : stats) {
    INFO(name);
    CHECK(torch::equal(loaded.at(name)->mean(), torch::tensor(ms.first, torch::kFloat64)));
    CHECK(torch::equal(loaded.at(name)->std(), torch::tensor(ms.second, torch::kFloat64)));
  }
  // Written back, the normalisers are the same bytes.
  const std::string again = scratch_dir("literal_again");
  for (const char* sub : {"cccae6", "M_CCCAE", "postfilter"}) fs::copy(dir + "/" + sub, again + "/" + sub);
  ex::write_run_manifest(again, ex::read_run_manifest(dir), sys.wave_norm, sys.embedding_norm, sys.motion_norm);
  for (const auto& [name, ms] : stats)
    for (const char* part : {"_mean.npy", "_std.npy"}) {
      INFO(name << part);
      CHECK(core::read_file(again + "/normalizers/" + name + part) == core::read_file(dir + "/normalizers/" + name + part));
    }
  const auto j = ex::export_run(dir, dir + "/../literal.pt");
  CHECK(j["max_abs_diff_vs_reference"].get<double>() < 1e-5);
  // Non-finite or non-positive statistics: an error naming the file.
  test::write_npy_f8_literal(dir + "/normalizers/motion_std.npy", "(3,)", {0.3, 0.0, 1.5});
  CHECK_THROWS_WITH(ex::load_run(dir), Catch::Contains("motion_std.npy") && Catch::Contains("> 0"));
  test::write_npy_f8_literal(dir + "/normalizers/motion_std.npy", "(3,)", {0.3, 0.0625, 1.5});
  test::write_npy_f8_literal(dir + "/normalizers/motion_mean.npy", "(3,)", {0.125, INFINITY, 2.0});
  CHECK_THROWS_WITH(ex::load_run(dir), Catch::Contains("motion_mean.npy") && Catch::Contains("finite"));
  test::write_npy_f8_literal(dir + "/normalizers/motion_mean.npy", "(2,)", {0.125, 2.0});
  CHECK_THROWS_WITH(ex::load_run(dir), Catch::Contains("motion_std.npy") && Catch::Contains("one size"));
}

namespace {

struct TinyBodyRun {
  std::string dir;
  ex::BodyRunManifest manifest;
  std::shared_ptr<nn::NetworkImpl> encoder, regressor, postfilter;
  core::Normalizer wave, embedding, motion;
  torch::Tensor values;                // [9] column values
  std::vector<int64_t> modelled{0, 1, 2, 4, 7};  // channel index of each modelled column
};

// A chapter-5 body run directory: small randomly initialised double DCCCAE, frame-to-sequence
// and post-filter (the recipe's architectures, smaller), 3 joints of which 5 columns are modelled.
TinyBodyRun make_body_run(const std::string& name) {
  TinyBodyRun r;
  r.dir = scratch_dir(name);
  auto& m = r.manifest;
  m.encoder_dir = "D-DCCCAE";
  m.regressor_dir = "M_D-DCCCAE";
  m.postfilter_dir = "postfilter";
  m.encoder_model = core::ConfigNode::load_string(
      "{type: double_dcccae, wave_frame_dim: 50, wave_context: 3, wave_hidden: [16], wave_embedding: 6, "
      "motion_dim: 5, motion_frames: 6, motion_hidden: [12], motion_embedding: 4, activation: tanh, "
      "wave_view: block}", "encoder");  // a 6-frame block holds no t±3 view
  m.regressor_model = core::ConfigNode::load_string(
      "{type: frame_to_sequence, wave_embedding: 6, hidden: [8], motion_embedding: 4, decoder_hidden: [12], "
      "motion_dim: 5, motion_frames: 6, activation: tanh}", "regressor");
  m.postfilter_model = core::ConfigNode::load_string(
      "{type: postfilter, window: 10, hop: 5, dim: 5, hidden: [16], bottleneck: 8, activation: tanh}", "postfilter");
  m.sample_rate = 2000;
  m.fps = 20;
  for (const char* j : {"Hips", "Spine", "Head"})
    for (const char* a : {"_rx", "_ry", "_rz"}) m.channels.push_back(std::string(j) + a);
  for (auto i : r.modelled) m.modelled.push_back(m.channels[i]);
  m.info = {{"recipe", "test"}};
  torch::manual_seed(21);
  r.encoder = nn::build_network(m.encoder_model);
  r.regressor = nn::build_network(m.regressor_model);
  r.postfilter = nn::build_network(m.postfilter_model);
  save_networks(r.dir, {{r.encoder, m.encoder_dir}, {r.regressor, m.regressor_dir}, {r.postfilter, m.postfilter_dir}});
  r.wave = random_norm(50, 0.2);
  r.embedding = random_norm(6, 1.0);
  r.motion = random_norm(5, 0.3);
  r.values = torch::randn({9}, torch::kFloat64);
  ex::write_body_run_manifest(r.dir, m, r.wave, r.embedding, r.motion, r.values);
  return r;
}

}  // namespace

TEST_CASE("export --run: a body (D-DCCCAE) run directory equals its networks run as the recipe runs them",
          "[export][run][body]") {
  TinyBodyRun r = make_body_run("body");
  const std::string out = r.dir + "/../body.pt";
  const auto j = ex::export_run(r.dir, out);
  REQUIRE(j["max_abs_diff_vs_reference"].get<double>() < 1e-5);
  const ex::Model model = ex::Model::load(out);
  REQUIRE(model.sample_rate() == 2000);
  REQUIRE(model.fps() == 20);
  REQUIRE(model.channels() == r.manifest.channels);
  REQUIRE(model.representation() == "rotvec");
  // Latency: stacking 3 + the blocks' 3 future frames (6 frames, 3 before t) + post-filter 9.
  REQUIRE(model.meta()["latency_frames"] == 15);
  // Signals of many frames and of fewer frames than a block.
  for (int64_t n : {2000 * 4 + 37, 250}) {
    INFO("samples: " << n);
    torch::Tensor wave = test::test_waveform(n, 2000, 9);
    torch::NoGradGuard g;
    audio::WaveConfig wc;
    wc.sample_rate = 2000;
    wc.window_ms = 25;
    torch::Tensor x = r.wave.apply(audio::wave_features(wave, 2000, 20, wc), torch::kFloat32);
    torch::Tensor e = r.embedding.apply(per_frame(*r.encoder, x), torch::kFloat32);
    torch::Tensor blocks = per_frame(*r.regressor, e);
    torch::Tensor z = nn::overlap_blocks(blocks, 6, 5, r.regressor->layout().target_before);
    nn::AutoencoderFilter pf(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(r.postfilter));
    torch::Tensor y = r.motion.invert(pf.apply(z), torch::kFloat32).to(torch::kFloat64);
    torch::Tensor want = r.values.unsqueeze(0).repeat({y.size(0), 1});
    want.index_copy_(1, torch::tensor(r.modelled, torch::kLong), y);
    torch::Tensor got = model.forward(wave);
    REQUIRE(got.sizes() == want.sizes());
    REQUIRE(got.size(0) == n * 20 / 2000);
    const double diff = (got.to(torch::kFloat64) - want).abs().max().item<double>();
    INFO("max |exported - networks| = " << diff);
    REQUIRE(diff < 1e-5);
    // Unmodelled columns hold their value exactly (float32).
    for (int64_t c : {3, 5, 6, 8})
      REQUIRE((got.select(1, c) == static_cast<float>(r.values[c].item<double>())).all().item<bool>());
    REQUIRE((ex::synthesize(model, wave) - got).abs().max().item<double>() < 1e-5);
    REQUIRE((ex::synthesize(model, wave, 0.13) - got).abs().max().item<double>() < 1e-5);
  }
}

TEST_CASE("a body model streams: chunks of 1, 7 and 400 samples give the batch rows of their index",
          "[export][run][body][stream]") {
  TinyBodyRun r = make_body_run("body_stream");
  const std::string out = r.dir + "/../body_stream.pt";
  ex::export_run(r.dir, out);
  const ex::Model model = ex::Model::load(out);
  // Closed form: hop 100 samples; 3 stacked future frames + block_overlap's 3 (block t holds
  // frames t - 3 .. t + 2) + post-filter 10 - 1, and then max(50 - 25, 100) samples: frame t's
  // 50-sample window ends at t * 100 + 25, but the frame exists only at (t + 1) * 100 samples.
  const int64_t hop = 100, latency = (3 + 3 + 9) * hop + 100;
  for (int64_t n : {2000 * 4 + 37, 250}) {
    torch::Tensor wave = test::test_waveform(n, 2000, 11);
    torch::Tensor batch = model.forward(wave);
    REQUIRE(batch.size(0) == n / hop);
    // Neighbouring rows differ clearly, so a stream shifted by one row cannot pass.
    if (batch.size(0) > 1)
      REQUIRE((batch.slice(0, 1) - batch.slice(0, 0, -1)).abs().amax(1).min().item<double>() > 1e-4);
    for (int64_t chunk : {1, 7, 400}) {
      for (bool fixed : {false, true}) {
        ex::Streamer s(model, ex::StreamOptions{fixed});
        REQUIRE(s.latency_samples() == latency);
        std::vector<torch::Tensor> parts;
        for (int64_t pos = 0; pos < n; pos += chunk) {
          const int64_t end = std::min(pos + chunk, n);
          torch::Tensor y = s.push(wave.slice(0, pos, end));
          const int64_t k = y.size(0), last = s.frames_out();
          if (k > 0) {
            INFO("n " << n << ", chunk " << chunk << ", fixed " << fixed << ", rows " << last - k << ".." << last);
            REQUIRE(y.size(1) == 9);
            REQUIRE((y - batch.slice(0, last - k, last)).abs().max().item<double>() < 1e-5);
          }
          const int64_t due = std::min<int64_t>(end < latency ? 0 : (end - latency) / hop + 1, batch.size(0));
          if (fixed)
            REQUIRE(s.frames_out() == due);
          else
            REQUIRE(s.frames_out() >= due);
          parts.push_back(y);
        }
        parts.push_back(s.finish());
        torch::Tensor streamed = torch::cat(parts);
        REQUIRE(streamed.size(0) == batch.size(0));
        REQUIRE((streamed - batch).abs().max().item<double>() < 1e-5);
      }
    }
  }
}

TEST_CASE("export --run: a body run's skeleton is recorded in the file, path-free, and drives BVH output",
          "[export][run][body][skeleton]") {
  const std::string walk = MOTION_TEST_FIXTURES_DIR "/motion/pymo_walk_120fps.bvh";  // has Hips, Spine, Head
  const ::motion::motion::Bvh ref = ::motion::motion::read_bvh(walk);
  TinyBodyRun r = make_body_run("body_skeleton");
  fs::copy_file(walk, r.dir + "/skeleton.bvh");
  r.manifest.skeleton = "skeleton.bvh";
  ex::write_body_run_manifest(r.dir, r.manifest, r.wave, r.embedding, r.motion, r.values);
  REQUIRE(core::read_file(r.dir + "/export.yaml").find("skeleton: skeleton.bvh") != std::string::npos);
  const std::string out = r.dir + "/../body_skeleton.pt";
  REQUIRE(ex::export_run(r.dir, out)["skeleton"] == true);
  const ex::Model model = ex::Model::load(out);
  REQUIRE(model.has_skeleton());
  const auto& k = model.meta()["skeleton"];
  CHECK(k["format"] == "bvh");
  CHECK(k["format_version"] == ex::kSkeletonFormatVersion);
  // Path-free: neither the run directory nor the source tree appear in it.
  CHECK(model.skeleton_bvh().find(r.dir) == std::string::npos);
  CHECK(model.skeleton_bvh().find(MOTION_TEST_FIXTURES_DIR) == std::string::npos);
  CHECK(model.skeleton_bvh().find('/') == std::string::npos);
  // The hierarchy of the reference and its first frame, at the model's frame rate.
  const ::motion::motion::Bvh got = ex::model_skeleton(model);
  REQUIRE(got.joint_names() == ref.joint_names());
  for (size_t i = 0; i < ref.joints.size(); ++i) {
    CHECK(got.joints[i].parent == ref.joints[i].parent);
    CHECK(got.joints[i].channels == ref.joints[i].channels);
    for (int a = 0; a < 3; ++a) CHECK(got.joints[i].offset[a] == Approx(ref.joints[i].offset[a]).margin(1e-9));
  }
  REQUIRE(got.frames() == 1);
  CHECK((got.motion[0] - ref.motion[0]).abs().max().item<double>() < 1e-6);
  CHECK(got.frame_time == Approx(1.0 / 20));
  // BVH output without --skeleton uses the recorded one: the same file as with the reference.
  const torch::Tensor y = model.forward(test::test_waveform(4000, 2000, 3));
  const std::string a = r.dir + "/../recorded.bvh", b = r.dir + "/../given.bvh";
  ex::write_motion(a, y, model);
  ex::write_motion(b, y, model, walk);
  CHECK(core::read_file(a) == core::read_file(b));
  // A file without a skeleton (the earlier format) still loads; BVH output then needs one.
  const std::string bare = r.dir + "/../body_bare.pt";
  {
    std::string text = core::read_file(r.dir + "/export.yaml");
    text.replace(text.find("skeleton: skeleton.bvh"), 22, "");
    std::ofstream(r.dir + "/export.yaml") << text;
  }
  REQUIRE(ex::export_run(r.dir, bare)["skeleton"] == false);
  REQUIRE_FALSE(ex::Model::load(bare).has_skeleton());
  REQUIRE_THROWS_WITH(ex::write_motion(a, y, ex::Model::load(bare)), Catch::Contains("--skeleton"));
}

TEST_CASE("a model file's skeleton: unknown versions and missing joints are errors naming the file",
          "[export][skeleton]") {
  const std::string dir = scratch_dir("skeleton_errors");
  const std::string walk = MOTION_TEST_FIXTURES_DIR "/motion/pymo_walk_120fps.bvh";
  torch::manual_seed(4);
  ex::PipelineSpec spec = test::small_body_spec();  // Hips, Spine, Head
  spec.skeleton = ex::skeleton_text(::motion::motion::read_bvh(walk), spec.channels, spec.fps, walk);
  const std::string good = dir + "/good.pt";
  ex::export_model(spec, good);
  REQUIRE(ex::Model::load(good).has_skeleton());
  // meta.json rewritten: the module saved again with another extra file.
  auto rewrite = [&](const std::string& name, const std::function<void(nlohmann::json&)>& edit) {
    torch::jit::ExtraFilesMap extra{{"meta.json", ""}};
    auto module = torch::jit::load(good, torch::kCPU, extra);
    nlohmann::json meta = nlohmann::json::parse(extra["meta.json"]);
    edit(meta);
    const std::string path = dir + "/" + name;
    module.save(path, {{"meta.json", meta.dump()}});
    return path;
  };
  const std::string v2 = rewrite("v2.pt", [](nlohmann::json& m) { m["skeleton"]["format_version"] = 2; });
  REQUIRE_THROWS_WITH(ex::Model::load(v2), Catch::Contains(v2) && Catch::Contains("skeleton format_version 2"));
  const std::string nohead = rewrite("nohead.pt", [](nlohmann::json& m) {
    std::string t = m["skeleton"]["bvh"];
    t.replace(t.find("JOINT Head"), 10, "JOINT Heed");
    m["skeleton"]["bvh"] = t;
  });
  REQUIRE_THROWS_WITH(ex::Model::load(nohead), Catch::Contains(nohead) && Catch::Contains("no joint Head"));
  const std::string broken = rewrite("broken.pt", [](nlohmann::json& m) { m["skeleton"]["bvh"] = "HIERARCHY\nROOT"; });
  REQUIRE_THROWS_WITH(ex::Model::load(broken), Catch::Contains(broken) && Catch::Contains("skeleton"));
  // Recording a skeleton: every driven joint must be there, with 3 rotation channels.
  ::motion::motion::Bvh cut = ::motion::motion::read_bvh(walk);
  cut.joints[2].name = "Neck";  // Head
  REQUIRE_THROWS_WITH(ex::skeleton_text(cut, spec.channels, 20, "cut.bvh"),
                      Catch::Contains("cut.bvh") && Catch::Contains("no joint Head"));
  REQUIRE_THROWS_WITH(ex::skeleton_text(cut, {"rx", "ry", "rz"}, 20, "cut.bvh"), Catch::Contains("<joint>_rx"));
}

TEST_CASE("export --run: body run directory errors name the file and key", "[export][run][body]") {
  TinyBodyRun r = make_body_run("body_errors");
  const std::string out = r.dir + "/../bad_body.pt";
  const std::string manifest = r.dir + "/export.yaml";
  const std::string text = core::read_file(manifest);
  auto rewrite = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto at = t.find(from);
    REQUIRE(at != std::string::npos);
    t.replace(at, from.size(), to);
    std::ofstream(manifest) << t;
  };
  auto expect_error = [&](const std::string& what) {
    REQUIRE_THROWS_WITH(ex::export_run(r.dir, out), Catch::Contains(what));
    REQUIRE(!fs::exists(out));
  };
  rewrite("    - Head_ry\n  values", "    - Head_yr\n  values");
  expect_error("columns.modelled");
  rewrite("type: frame_to_sequence", "type: postfilter");
  expect_error("regressor.model");
  rewrite("columns:", "colums:");
  expect_error("colums");
  std::ofstream(manifest) << text;
  fs::remove(r.dir + "/normalizers/columns.npy");
  expect_error("columns.npy");
  REQUIRE_THROWS_WITH(ex::read_run_manifest(r.dir), Catch::Contains("body_ddcccae"));
  // Sizes that do not chain: a motion normaliser for 4 columns.
  REQUIRE_THROWS_AS(ex::write_body_run_manifest(r.dir, r.manifest, r.wave, r.embedding, random_norm(4, 1.0), r.values),
                    ShapeError);
}
