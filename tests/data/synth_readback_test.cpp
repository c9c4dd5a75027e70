// Synthetic corpora read back by libmotion's own readers (motion::read_uoe_*, read_iemocap_head,
// read_bvh, the rigid-body fit) and the speech-motion relation measured with eval::local_cca.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>

#include "common/scratch_dir.h"
#include "libmotion/audio/io.h"
#include "libmotion/data/synth/body.h"
#include "libmotion/data/synth/corpus.h"
#include "libmotion/data/synth/model.h"
#include "libmotion/data/synth/rng.h"
#include "libmotion/eval/cca.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/kabsch.h"
#include "libmotion/motion/readers.h"
#include "libmotion/motion/rotations.h"

using namespace motion::data::synth;
namespace fs = std::filesystem;
namespace mm = motion::motion;

namespace {

fs::path fresh(const std::string& name) {
  const fs::path p = ::motion::testing::scratch_path("synth_" + name);
  fs::remove_all(p);
  return p;
}

}  // namespace

TEST_CASE("uoe markers give back the head rotations through the rigid-body fit", "[synth][readback]") {
  const auto root = fresh("uoe");
  CorpusOptions o;
  o.subjects = 1;
  o.recordings = 1;
  o.minutes = 1.0;
  o.seed = 21;
  write_corpus(root.string(), o);
  const auto markers = mm::read_uoe_markers((root / "A/rec01_markers.csv").string());
  CHECK(markers.fps == 100);
  CHECK(markers.frames() == 6000);
  CHECK(mm::marker_names(markers) == marker_names());
  const auto head = mm::read_uoe_head((root / "A/rec01_head.csv").string());
  CHECK(head.fps == 100);
  // The audio reads back through audio::read_audio as the generated microphones.
  const auto wav = motion::audio::read_audio((root / "A/rec01.wav").string());
  CHECK(wav.sample_rate == 16000);
  REQUIRE(wav.channels() == 3);
  REQUIRE(wav.frames() == 60 * 16000);
  {
    const uint64_t seed = recording_seed(o, 0, 0);
    const auto conv = generate_conversation(make_subject(21, 0), make_subject(21, 1000), 60, seed);
    const auto s0 = synthesize_speech(conv.prosody[0], 60, 16000, derive_seed(seed, {20}));
    const auto s1 = synthesize_speech(conv.prosody[1], 60, 16000, derive_seed(seed, {21}));
    const auto mics = record_channels(s0, s1, 16000, seed, 3);
    CHECK((wav.samples - mics).abs().max().item<float>() <= 1.0f / 32767 + 1e-6f);
  }
  const auto fit = mm::head_motion(markers);
  const auto valid = fit.valid;
  CHECK(valid.logical_not().sum().item<int64_t>() < 300);  // losses rarely leave < 3 markers
  auto diff = (fit.rotation.data - head.data).index({valid}).abs();
  INFO("max |fit - head.csv| " << diff.max().item<double>());
  // 0.2 mm marker noise on a ~100 mm marker set: a few milliradians.
  CHECK(diff.max().item<double>() < 0.01);
  CHECK(diff.mean().item<double>() < 0.002);
  fs::remove_all(root);
}

TEST_CASE("iemocap MOCAP_head reads back as the generated rotation", "[synth][readback]") {
  const auto root = fresh("iemocap");
  CorpusOptions o;
  o.layout = Layout::kIemocap;
  o.subjects = 1;
  o.recordings = 1;
  o.minutes = 0.5;
  o.seed = 22;
  write_corpus(root.string(), o);
  const auto h = mm::read_iemocap_head((root / "Session1/dialog/MOCAP_head/Ses01F_impro01.txt").string());
  CHECK(h.rotation.fps == 120);
  // Frame# 1..3599 at Time = Frame# / 120: the generated poses at those times.
  REQUIRE(h.rotation.frames() == 3599);
  CHECK(h.time[0].item<double>() == Approx(1.0 / 120).margin(1e-4));
  // The same head motion, regenerated in memory with the corpus's per-recording seed.
  const uint64_t seed = recording_seed(o, 0, 0);
  const auto conv = generate_conversation(make_subject(22, 0, 1), make_subject(22, 1, 0), 30, seed);
  const auto gen = generate_head(conv, 120, seed);
  // 4-decimal degrees in the file: ~1e-6 rad.
  CHECK((h.rotation.data - gen.rotvec.slice(0, 1)).abs().max().item<double>() < 1e-5);
  CHECK((h.translation.data - gen.translation.slice(0, 1)).abs().max().item<double>() < 1e-3);
  fs::remove_all(root);
}

TEST_CASE("trinity BVH reads back; joint selection and forward kinematics work on it", "[synth][readback]") {
  const auto root = fresh("trinity");
  CorpusOptions o;
  o.layout = Layout::kTrinity;
  o.subjects = 1;
  o.recordings = 1;
  o.minutes = 0.5;
  o.seed = 23;
  o.sample_rate = 16000;
  write_corpus(root.string(), o);
  const auto bvh = mm::read_bvh((root / "Motion/Recording_001.bvh").string());
  CHECK(bvh.joints.size() == 64);
  CHECK(bvh.fps() == Approx(60).epsilon(1e-5));
  CHECK(bvh.frames() == 1800);
  for (const auto& j : bvh.joints) CHECK(j.rotation_order() == "ZXY");
  CHECK(mm::genea_upper_body_joints() == upper_body_joint_names());
  const auto upper = mm::positions_clip(bvh, mm::genea_upper_body_joints());
  CHECK(upper.dims() == 45);
  // The file's values equal the generator's to the 4 written decimals.
  const uint64_t seed = recording_seed(o, 0, 0);
  const auto conv =
      generate_conversation(make_subject(23, 0, 0), make_subject(23, 5001), 30, seed);
  const auto body = generate_body(conv, generate_head(conv, 60, seed), seed);
  CHECK((bvh.motion - body.channels).abs().max().item<double>() <= 5.0001e-5);
  // The fast formatter and motion::format_bvh describe the same skeleton and motion.
  const auto ref = mm::parse_bvh(mm::format_bvh(to_bvh(body)), "format_bvh");
  CHECK(ref.joint_names() == bvh.joint_names());
  CHECK(torch::allclose(mm::forward_kinematics(ref), mm::forward_kinematics(bvh), 0, 1e-3));
  // Plausible pose: hands below the shoulders and inside arm's reach; head above the neck.
  const auto pos = mm::forward_kinematics(bvh);
  const auto idx = [&](const std::string& n) { return bvh.joint_index(n); };
  for (const char* side : {"Right", "Left"}) {
    auto hand = pos.select(1, idx(std::string(side) + "Hand"));
    auto shoulder = pos.select(1, idx(std::string(side) + "Arm"));
    CHECK((hand.select(1, 1) < shoulder.select(1, 1)).all().item<bool>());
    CHECK(((hand - shoulder).norm(2, 1) < 54).all().item<bool>());
  }
  CHECK((pos.select(1, idx("Head")).select(1, 1) > pos.select(1, idx("Neck")).select(1, 1))
            .all().item<bool>());
  // Legs and fingers move (joint selection matters).
  CHECK(pos.select(1, idx("RightHandIndex3")).std(0).max().item<double>() > 0.5);
  CHECK(bvh.motion.select(1, bvh.joints[idx("LeftUpLeg")].first_channel).std().item<double>() > 0.5);
  // The BVH head orientation relative to Spine3 is the head model's rotation.
  const auto G = mm::global_rotations(bvh);
  auto rel = G.select(1, idx("Spine3")).transpose(1, 2).matmul(G.select(1, idx("Head")));
  auto rv = mm::matrix_to_rotvec(rel);
  const auto hm = generate_head(conv, 60, seed);
  CHECK((rv - hm.rotvec).abs().max().item<double>() < 1e-4);
  fs::remove_all(root);
}

TEST_CASE("local CCA of head motion and generating prosody is moderate", "[synth][cca]") {
  // 3 subjects x 2 recordings x 2 minutes, in memory. Intended ranges (docs/synthetic_corpora.md):
  // zero lag 0.15-0.40, at the subject's lag 0.35-0.70, chance (another recording's prosody)
  // below 0.12.
  double zero = 0, lagged = 0, chance = 0;
  int n = 0;
  std::vector<torch::Tensor> drivers, heads;
  std::vector<int64_t> lags;
  for (int64_t s = 0; s < 3; ++s)
    for (int64_t r = 0; r < 2; ++r) {
      const uint64_t seed = derive_seed(99, {static_cast<uint64_t>(s), static_cast<uint64_t>(r)});
      const auto conv = generate_conversation(make_subject(99, s), make_subject(99, 100 + s * 10 + r),
                                              120, seed);
      const auto head = generate_head(conv, 100, seed);
      drivers.push_back(prosody_drivers(conv.prosody[0], 100, 12000).to(torch::kFloat64));
      heads.push_back(head.rotvec);
      lags.push_back(std::lround(conv.target.lag_s * 100));
    }
  for (size_t i = 0; i < drivers.size(); ++i) {
    const auto& x = drivers[i];
    const auto& y = heads[i];
    const int64_t L = lags[i];
    zero += motion::eval::local_cca(x, y).score;
    lagged += motion::eval::local_cca(x.slice(0, 0, 12000 - L), y.slice(0, L, 12000)).score;
    chance += motion::eval::local_cca(drivers[(i + 1) % drivers.size()], y).score;
    ++n;
  }
  zero /= n;
  lagged /= n;
  chance /= n;
  WARN("local CCA zero lag " << zero << ", at the lag " << lagged << ", chance " << chance);
  CHECK(zero > 0.15);
  CHECK(zero < 0.40);
  CHECK(lagged > 0.35);
  CHECK(lagged < 0.70);
  CHECK(chance < 0.12);
  // Without the random parts the relation is much stronger: the mixture is what keeps it moderate.
  HeadConfig det;
  det.drift = det.jitter = det.backchannel = 0;
  const uint64_t seed = derive_seed(99, {0, 0});
  const auto conv = generate_conversation(make_subject(99, 0), make_subject(99, 100), 120, seed);
  const auto hd = generate_head(conv, 100, seed, det);
  const int64_t L = lags[0];
  const double det_lagged =
      motion::eval::local_cca(drivers[0].slice(0, 0, 12000 - L), hd.rotvec.slice(0, L, 12000)).score;
  WARN("deterministic head, at the lag " << det_lagged);
  CHECK(det_lagged > lagged + 0.1);
}
