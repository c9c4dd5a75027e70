// Corpora written by `motion datagen` (data/synth) read back through the corpus loaders
// (data::load_corpus): counts, durations, speaking masks against the generator's own turns,
// splits, window contents at segment edges, audio/motion alignment by impulses, the feature
// cache. The references are the generator's in-memory conversation (regenerated from the
// per-recording seed) and closed-form frame indices, not the loader's earlier output.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "common/scratch_dir.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/dataset.h"
#include "libmotion/data/splits.h"
#include "libmotion/data/synth/corpus.h"
#include "libmotion/data/synth/model.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/readers.h"

namespace fs = std::filesystem;
namespace synth = motion::data::synth;
using namespace motion::data;

namespace {

fs::path fresh(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("corpora_datagen_" + name);
  fs::remove_all(d);
  return d;
}

synth::CorpusOptions options(synth::Layout layout, int64_t subjects, int64_t recordings, double seconds,
                             uint64_t seed) {
  synth::CorpusOptions o;
  o.layout = layout;
  o.subjects = subjects;
  o.recordings = recordings;
  o.minutes = seconds / 60.0;
  o.seed = seed;
  o.sample_rate = 16000;  // also for trinity: the loaders do not depend on the rate
  return o;
}

// The conversation of recording r of subject (session) s, regenerated in memory with the
// corpus's per-recording seed and the parties each layout uses (data/synth/corpus.cpp).
synth::Conversation conversation(const synth::CorpusOptions& o, int64_t s, int64_t r) {
  const double D = o.minutes * 60.0;
  const uint64_t seed = synth::recording_seed(o, s, r);
  switch (o.layout) {
    case synth::Layout::kUoe:
      return synth::generate_conversation(synth::make_subject(o.seed, s),
                                          synth::make_subject(o.seed, 1000 + s * 100 + r), D, seed);
    case synth::Layout::kIemocap: {
      const auto f = synth::make_subject(o.seed, 2 * s, 1), m = synth::make_subject(o.seed, 2 * s + 1, 0);
      return r % 2 == 0 ? synth::generate_conversation(f, m, D, seed)
                        : synth::generate_conversation(m, f, D, seed);
    }
    case synth::Layout::kTrinity: {
      const int64_t take = s * o.recordings + r + 1;
      return synth::generate_conversation(synth::make_subject(o.seed, s, 0),
                                          synth::make_subject(o.seed, 5000 + take), D, seed);
    }
  }
  return {};
}

// Frames t with t / fps inside a turn of `speaker`.
torch::Tensor turn_frames(const synth::Conversation& c, int speaker, int64_t T, double fps) {
  auto m = torch::zeros({T}, torch::kBool);
  for (const auto& tr : c.turns)
    if (tr.speaker == speaker)
      for (int64_t t = 0; t < T; ++t)
        if (t / fps >= tr.start && t / fps < tr.end) m[t] = true;
  return m;
}

// Number of frames where `a` and `b` differ that are not within one frame of a turn boundary.
int64_t mismatches_off_boundaries(const torch::Tensor& a, const torch::Tensor& b,
                                  const synth::Conversation& c, int speaker, double fps) {
  int64_t n = 0;
  for (int64_t t = 0; t < a.size(0); ++t) {
    if (a[t].item<bool>() == b[t].item<bool>()) continue;
    bool near = false;
    for (const auto& tr : c.turns)
      if (tr.speaker == speaker)
        near = near || std::abs(t / fps - tr.start) <= 1.0 / fps + 1e-9 ||
               std::abs(t / fps - tr.end) <= 1.0 / fps + 1e-9;
    if (!near) ++n;
  }
  return n;
}

int64_t count(const torch::Tensor& mask) { return mask.sum().item<int64_t>(); }

// Adds `value` to the sample of channel `channel` nearest to `seconds` (rewrites the file).
void add_impulse(const std::string& wav, int64_t channel, double seconds, float value) {
  auto a = motion::audio::read_audio(wav);
  const int64_t i = std::llround(seconds * a.sample_rate);
  a.samples[channel][i] += value;
  motion::audio::write_audio(wav, a);
}

// (frame, column) of the largest |a - b| (the first in row-major order), and how many frames
// differ at all.
std::tuple<int64_t, int64_t, int64_t> largest_change(const torch::Tensor& a, const torch::Tensor& b) {
  auto d = (a - b).abs();
  const int64_t flat = d.argmax().item<int64_t>();
  const int64_t changed = count(d.amax(1) > 1e-6);
  return {flat / d.size(1), flat % d.size(1), changed};
}

// The impulse's sample at `seconds` is the centre (column 50 of the W = 100 samples of the
// 4 kHz wave features) of frame round(seconds * fps), and the largest change of the features;
// with 10 ms hops it is also column 90 of the frame before and column 10 of the frame after.
// The 16 -> 4 kHz resampling spreads it over a few samples, so nearby frames change a little;
// nothing changes further than the window reaches.
void check_impulse(const torch::Tensor& after, const torch::Tensor& before, double seconds, double fps) {
  auto d = (after - before).abs();
  const float peak = d.max().item<float>();
  const int64_t t = std::llround(seconds * fps);
  CHECK(d[t][50].item<float>() == peak);
  if (fps == 100) {
    CHECK(d[t - 1][90].item<float>() == peak);
    CHECK(d[t + 1][10].item<float>() == peak);
  }
  CHECK(d.eq(peak).sum().item<int64_t>() == (fps == 100 ? 3 : 1));
  auto changed = (d.amax(1) > 1e-6).nonzero().flatten();
  CHECK(changed.min().item<int64_t>() >= t - 3);
  CHECK(changed.max().item<int64_t>() <= t + 3);
}

}  // namespace

TEST_CASE("datagen uoe corpus through the loader: counts, masks, 6/2/2 split, window edges",
          "[corpus][datagen]") {
  const auto root = fresh("uoe");
  const auto o = options(synth::Layout::kUoe, 2, 10, 5.0, 31);
  synth::write_corpus(root.string(), o);
  const Corpus c = load_corpus(Layout::kUoe, root.string(), {});
  REQUIRE(c.recordings.size() == 20);
  CHECK(c.scan.subjects == std::vector<std::string>{"A", "B"});
  CHECK(c.scan.skipped.empty());
  for (const auto& f : c.scan.recordings) CHECK(f.motion_source == MotionSource::kUoeMarkers);
  for (size_t k = 0; k < c.recordings.size(); ++k) {
    const Recording& r = c.recordings[k];
    const int64_t s = static_cast<int64_t>(k / 10), n = static_cast<int64_t>(k % 10);
    INFO(r.subject << "/" << r.id);
    CHECK(r.subject == synth::uoe_subject_name(s));
    CHECK(r.id == (n + 1 < 10 ? "rec0" : "rec") + std::to_string(n + 1));
    CHECK(r.fps == 100);
    CHECK(r.frames() == 500);  // 5 s at 100 fps, audio and motion agree exactly
    CHECK(r.trimmed_s == 0);
    CHECK(r.features.sizes() == torch::IntArrayRef({500, 100}));  // 25 ms at 4 kHz
    CHECK(r.motion.sizes() == torch::IntArrayRef({500, 3}));
    CHECK_FALSE(torch::isnan(r.motion).any().item<bool>());
    // Speaking = the target's generated turns (the file's 3-decimal times move a boundary by at
    // most one frame); listening = the partner's turns, never marked speaking.
    const auto conv = conversation(o, s, n);
    const auto own = turn_frames(conv, 0, 500, 100), partner = turn_frames(conv, 1, 500, 100);
    CHECK(mismatches_off_boundaries(r.speaking, own, conv, 0, 100) == 0);
    CHECK(count(r.speaking & partner) <= 2);
    CHECK(count(r.speaking) > 0);
    CHECK(count(partner & ~r.speaking) > 0);
  }
  // Per subject by recording, 6 / 2 / 2 in sorted-id order, whole recordings.
  const Split sp = make_split(c.keys(), SplitConfig{});
  REQUIRE(sp.train.size() == 12);
  REQUIRE(sp.valid.size() == 4);
  REQUIRE(sp.test.size() == 4);
  CHECK(sp.unused.empty());
  auto ids = [&](const std::vector<Segment>& segs, const std::string& subject) {
    std::vector<std::string> out;
    for (const auto& g : segs) {
      const Recording& r = c.recordings[g.recording];
      CHECK(g.begin == 0);
      CHECK(g.end == r.frames());
      if (r.subject == subject) out.push_back(r.id);
    }
    return out;
  };
  for (const std::string s : {"A", "B"}) {
    CHECK(ids(sp.train, s) == std::vector<std::string>{"rec01", "rec02", "rec03", "rec04", "rec05", "rec06"});
    CHECK(ids(sp.valid, s) == std::vector<std::string>{"rec07", "rec08"});
    CHECK(ids(sp.test, s) == std::vector<std::string>{"rec09", "rec10"});
  }
  // Window contents at the segment edges (clamp: the edge frame repeats; drop: no anchor whose
  // window leaves the segment; speaking_only: anchors only on speaking frames).
  auto recs = std::make_shared<const std::vector<Recording>>(c.recordings);
  WindowDatasetOptions wo;
  wo.feature_window = WindowSpec::context(25);
  wo.flatten = false;
  WindowDataset all(recs, sp.valid, wo);
  CHECK(all.size().value() == 4 * 500);
  const Recording& r0 = c.recordings[sp.valid[0].recording];
  std::vector<size_t> first_last{0, 499};
  WindowBatch b = all.get_batch(first_last);
  REQUIRE(b.features.sizes() == torch::IntArrayRef({2, 51, 100}));
  for (int64_t j = 0; j < 51; ++j) {
    CHECK(torch::equal(b.features[0][j], r0.features[std::max<int64_t>(0, j - 25)]));
    CHECK(torch::equal(b.features[1][j], r0.features[std::min<int64_t>(499, 474 + j)]));
  }
  CHECK(torch::equal(b.motion[0][0], r0.motion[0]));
  CHECK(torch::equal(b.motion[1][0], r0.motion[499]));
  wo.edge = EdgeRule::kDrop;
  WindowDataset inner(recs, sp.valid, wo);
  CHECK(inner.size().value() == 4 * 450);
  CHECK(inner.anchor(0).second == 25);
  wo.edge = EdgeRule::kClamp;
  wo.speaking_only = true;
  wo.speaking_reach = 0;  // the centre frame alone
  WindowDataset speaking(recs, sp.valid, wo);
  int64_t speaking_frames = 0;
  for (const auto& g : sp.valid) speaking_frames += count(c.recordings[g.recording].speaking);
  CHECK(static_cast<int64_t>(speaking.size().value()) == speaking_frames);
  for (size_t i = 0; i < speaking.size().value(); i += 97) {
    const auto [rec, t] = speaking.anchor(i);
    CHECK(c.recordings[rec].speaking[t].item<bool>());
  }
  fs::remove_all(root);
}

TEST_CASE("datagen iemocap corpus through the loader: counts, wearer masks", "[corpus][datagen]") {
  const auto root = fresh("iemocap");
  const auto o = options(synth::Layout::kIemocap, 2, 2, 6.0, 32);
  synth::write_corpus(root.string(), o);
  const Corpus c = load_corpus(Layout::kIemocap, root.string(), {});
  REQUIRE(c.recordings.size() == 4);
  // One subject per session and marker wearer: Ses01F_impro01, Ses01M_impro02, ...
  CHECK(c.scan.subjects == std::vector<std::string>{"Ses01F", "Ses01M", "Ses02F", "Ses02M"});
  for (size_t k = 0; k < 4; ++k) {
    const Recording& r = c.recordings[k];
    const int64_t s = static_cast<int64_t>(k / 2), n = static_cast<int64_t>(k % 2);
    INFO(r.id);
    CHECK(r.fps == 100);
    CHECK(r.frames() == 600);  // 6 s: 720 rows at 120 fps -> 100 fps, audio 600 frames
    CHECK(r.motion.size(1) == 3);
    CHECK(c.scan.recordings[k].wearer == (n == 0 ? 'F' : 'M'));
    // The wearer's utterances, not the partner's.
    const auto conv = conversation(o, s, n);
    const auto own = turn_frames(conv, 0, 600, 100), partner = turn_frames(conv, 1, 600, 100);
    CHECK(mismatches_off_boundaries(r.speaking, own, conv, 0, 100) == 0);
    CHECK(count(r.speaking & partner) <= 2);
    CHECK(count(r.speaking) > 0);
    CHECK(count(partner & ~r.speaking) > 0);
  }
  fs::remove_all(root);
}

TEST_CASE("datagen trinity corpus through the loader: 15 joints at 20 fps, middle split, masks",
          "[corpus][datagen]") {
  const auto root = fresh("trinity");
  const auto o = options(synth::Layout::kTrinity, 1, 2, 40.0, 33);
  synth::write_corpus(root.string(), o);
  const Corpus c = load_corpus(Layout::kTrinity, root.string(), {});
  REQUIRE(c.recordings.size() == 2);
  CHECK(c.scan.subjects == std::vector<std::string>{"trinity"});
  for (size_t k = 0; k < 2; ++k) {
    const Recording& r = c.recordings[k];
    INFO(r.id);
    CHECK(r.id == "Recording_00" + std::to_string(k + 1));
    CHECK(r.fps == 20);
    CHECK(r.frames() == 800);  // 40 s; BVH 2400 frames at 60 fps -> 800 at 20 fps
    CHECK(r.motion.sizes() == torch::IntArrayRef({800, 45}));  // 15 joints x (x, y, z)
    CHECK(r.motion_channels.front() == motion::motion::genea_upper_body_joints().front() + "_X");
    // Hip-centric: Spine (first of the 15, a child of Hips) sits at its fixed bone length from
    // the origin in every frame, whatever the hips do.
    const auto skel = motion::motion::read_bvh((root / "Motion/Recording_001.bvh").string());
    const auto& spine = skel.joints[skel.joint_index("Spine")];
    REQUIRE(skel.joints[spine.parent].name == "Hips");
    const double bone = std::sqrt(spine.offset[0] * spine.offset[0] + spine.offset[1] * spine.offset[1] +
                                  spine.offset[2] * spine.offset[2]);
    const auto len = r.motion.slice(1, 0, 3).norm(2, 1);
    CHECK((len - bone).abs().max().item<float>() < 1e-3f);
    CHECK(r.motion.slice(1, 3).std().item<float>() > 1.0f);
    // Words (merged over pauses < 0.3 s) lie inside the actor's own turns: speaking frames are
    // a large part of the turns and never in the interlocutor's.
    const auto conv = conversation(o, 0, static_cast<int64_t>(k));
    const auto own = turn_frames(conv, 0, 800, 20), partner = turn_frames(conv, 1, 800, 20);
    CHECK(count(r.speaking & ~own) <= 2 * static_cast<int64_t>(conv.turns.size()));
    CHECK(count(r.speaking & own) > count(own) / 2);
    CHECK(count(r.speaking & partner) == 0);
    CHECK(count(partner & ~r.speaking) > 0);
  }
  // Trinity split: 25 s (500 frames) from the middle of each take validate, the rest trains.
  SplitConfig mid;
  mid.mode = SplitConfig::Mode::kMiddle;
  const Split sp = make_split(c.keys(), mid);
  REQUIRE(sp.valid.size() == 2);
  REQUIRE(sp.train.size() == 4);
  for (size_t k = 0; k < 2; ++k) {
    CHECK(sp.valid[k] == Segment{k, 150, 650});
    CHECK(sp.train[2 * k] == Segment{k, 0, 150});
    CHECK(sp.train[2 * k + 1] == Segment{k, 650, 800});
  }
  // Motion blocks never cross into the validation part (30-frame blocks, drop at the edges).
  auto recs = std::make_shared<const std::vector<Recording>>(c.recordings);
  WindowDatasetOptions wo;
  wo.feature_window = WindowSpec::context(3);
  wo.motion_window = WindowSpec::block(30);
  wo.edge = EdgeRule::kDrop;
  WindowDataset train(recs, sp.train, wo);
  CHECK(train.size().value() == 2 * 2 * (150 - 3 - 29));  // t - 3 >= begin, t + 29 < end
  for (size_t i = 0; i < train.size().value(); ++i) {
    const auto [rec, t] = train.anchor(i);
    const bool inside = (t - 3 >= 0 && t + 29 < 150) || (t - 3 >= 650 && t + 29 < 800);
    if (!inside) FAIL("anchor " << t << " of recording " << rec << " leaves its segment");
  }
  fs::remove_all(root);
}

TEST_CASE("datagen corpora: an audio impulse and a motion spike land on the same frame",
          "[corpus][datagen]") {
  // Frame rule (audio/framing.h, docs/corpora.md): frame t is time t / fps; the wave-feature
  // frame t is centred on sample round(t * rate / fps), column W / 2 of its W = 100 samples.
  LoadConfig cfg;
  SECTION("uoe: 2.35 s -> frame 235 at 100 fps") {
    const auto root = fresh("align_uoe");
    synth::write_corpus(root.string(), options(synth::Layout::kUoe, 1, 1, 5.0, 41));
    const fs::path dir = root / "A";
    fs::remove(dir / "rec01_markers.csv");  // the _head.csv path: row t is frame t
    const Corpus before = load_corpus(Layout::kUoe, root.string(), cfg);
    add_impulse((dir / "rec01.wav").string(), 0, 2.35, 0.5f);
    add_impulse((dir / "rec01.wav").string(), 1, 1.50, 0.5f);  // the partner's mic: no effect
    auto head = motion::motion::read_uoe_head((dir / "rec01_head.csv").string());
    head.data[235][0] += 0.3;
    motion::motion::write_uoe_head((dir / "rec01_head.csv").string(), head);
    const Corpus after = load_corpus(Layout::kUoe, root.string(), cfg);
    check_impulse(after.recordings[0].features, before.recordings[0].features, 2.35, 100);
    const auto [fm, cm, nm] = largest_change(after.recordings[0].motion, before.recordings[0].motion);
    CHECK(fm == 235);
    CHECK(cm == 0);
    CHECK(nm == 1);
    fs::remove_all(root);
  }
  SECTION("iemocap: MOCAP_head Time 2.35 s and the wearer's channel -> frame 235 at 100 fps") {
    const auto root = fresh("align_iemocap");
    synth::write_corpus(root.string(), options(synth::Layout::kIemocap, 1, 2, 5.0, 42));
    for (const std::string name : {"Ses01F_impro01", "Ses01M_impro02"}) {
      INFO(name);
      const fs::path dialog = root / "Session1/dialog";
      const Corpus before = load_corpus(Layout::kIemocap, root.string(), cfg);
      const size_t k = name[5] == 'F' ? 0 : 1;
      const int64_t wearer_channel = name[5] == 'F' ? 0 : 1;
      add_impulse((dialog / "wav" / (name + ".wav")).string(), wearer_channel, 2.35, 0.5f);
      add_impulse((dialog / "wav" / (name + ".wav")).string(), 1 - wearer_channel, 1.5, 0.5f);
      // The row whose Time column reads 2.3500 (frame 282 at 120 fps) gets +20 degrees pitch.
      const std::string path = (dialog / "MOCAP_head" / (name + ".txt")).string();
      auto h = motion::motion::read_iemocap_head(path);
      const int64_t row = (h.time - 2.35).abs().argmin().item<int64_t>();
      REQUIRE(h.time[row].item<double>() == Approx(2.35).margin(1e-6));
      h.angles.data[row][0] += 20.0;
      motion::motion::write_iemocap_head(path, h.angles, h.translation);
      const auto check = motion::motion::read_iemocap_head(path);
      REQUIRE(check.time[row].item<double>() == Approx(2.35).margin(1e-6));
      const Corpus after = load_corpus(Layout::kIemocap, root.string(), cfg);
      check_impulse(after.recordings[k].features, before.recordings[k].features, 2.35, 100);
      const auto [fm, cm, nm] = largest_change(after.recordings[k].motion, before.recordings[k].motion);
      CHECK(fm == 235);
      (void)cm;
      (void)nm;
    }
    fs::remove_all(root);
  }
  SECTION("trinity: 2.35 s -> frame 47 at 20 fps (BVH frame 141 at 60 fps)") {
    const auto root = fresh("align_trinity");
    synth::write_corpus(root.string(), options(synth::Layout::kTrinity, 1, 1, 5.0, 43));
    const Corpus before = load_corpus(Layout::kTrinity, root.string(), cfg);
    add_impulse((root / "Audio/Recording_001.wav").string(), 0, 2.35, 0.5f);
    const std::string bvh_path = (root / "Motion/Recording_001.bvh").string();
    auto bvh = motion::motion::read_bvh(bvh_path);
    const auto& elbow = bvh.joints[bvh.joint_index("RightForeArm")];
    bvh.motion[141][elbow.first_channel] += 30.0;
    motion::motion::write_bvh(bvh_path, bvh);
    const Corpus after = load_corpus(Layout::kTrinity, root.string(), cfg);
    check_impulse(after.recordings[0].features, before.recordings[0].features, 2.35, 20);
    const auto [fm, cm, nm] = largest_change(after.recordings[0].motion, before.recordings[0].motion);
    CHECK(fm == 47);
    CHECK(nm == 1);  // 60 -> 20 fps takes every third frame: the spike is in frame 47 only
    (void)cm;
    fs::remove_all(root);
  }
}

TEST_CASE("datagen corpus: the feature cache is hit on a second load and shared safely",
          "[corpus][datagen][cache]") {
  const auto root = fresh("cache");
  synth::write_corpus(root.string(), options(synth::Layout::kUoe, 2, 2, 4.0, 51));
  LoadConfig plain;
  const Corpus ref = load_corpus(Layout::kUoe, root.string(), plain);
  LoadConfig cfg;
  cfg.cache_dir = (root / ".cache_one").string();
  const Corpus first = load_corpus(Layout::kUoe, root.string(), cfg);
  CHECK(first.cache_misses == 4);
  CHECK(first.cache_hits == 0);
  const Corpus second = load_corpus(Layout::kUoe, root.string(), cfg);
  CHECK(second.cache_hits == 4);
  CHECK(second.cache_misses == 0);
  for (size_t k = 0; k < 4; ++k) CHECK(torch::equal(second.recordings[k].features, ref.recordings[k].features));
  // Two loads at once on an empty shared cache: each gets complete, correct features; the
  // folder ends with one entry (and sidecar) per recording and no temporary file.
  cfg.cache_dir = (root / ".cache_shared").string();
  Corpus a, b;
  std::thread ta([&] { a = load_corpus(Layout::kUoe, root.string(), cfg); });
  std::thread tb([&] { b = load_corpus(Layout::kUoe, root.string(), cfg); });
  ta.join();
  tb.join();
  for (size_t k = 0; k < 4; ++k) {
    CHECK(torch::equal(a.recordings[k].features, ref.recordings[k].features));
    CHECK(torch::equal(b.recordings[k].features, ref.recordings[k].features));
  }
  CHECK(a.cache_hits + a.cache_misses == 4);
  CHECK(b.cache_hits + b.cache_misses == 4);
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(cfg.cache_dir)) names.insert(e.path().filename().string());
  CHECK(names.size() == 8);
  for (const auto& n : names) CHECK((fs::path(n).extension() == ".npy" || fs::path(n).extension() == ".json"));
  const Corpus third = load_corpus(Layout::kUoe, root.string(), cfg);
  CHECK(third.cache_hits == 4);
  fs::remove_all(root);
}

TEST_CASE("datagen uoe markers: rigid fit, gap filling and masking against the generating rotations",
          "[corpus][datagen][missing]") {
  // The loader takes <rec>_markers.csv (Kabsch fit per frame, NaN when fewer than 3 markers,
  // gaps <= 10 frames slerped, longer or edge gaps masked); <rec>_head.csv holds the generating
  // rotation relative to the same reference frame: the ground truth.
  const auto root = fresh("markers");
  synth::write_corpus(root.string(), options(synth::Layout::kUoe, 1, 1, 30.0, 61));
  const std::string path = (root / "A/rec01_markers.csv").string();
  auto markers = motion::motion::read_uoe_markers(path);
  const auto truth = motion::motion::read_uoe_head((root / "A/rec01_head.csv").string());
  const int64_t T = markers.frames();
  REQUIRE(T == 3000);
  // Lose markers on purpose (on top of the generator's own losses): 2 of 4 markers for 5
  // frames (filled), 3 of 4 for 30 frames (masked), 3 of 4 over the last 4 frames (an edge gap).
  const double nan = std::nan("");
  auto lose = [&](int64_t a, int64_t b, std::vector<int64_t> which) {
    for (int64_t t = a; t < b; ++t)
      for (int64_t m : which) markers.data[t].slice(0, 3 * m, 3 * m + 3).fill_(nan);
  };
  lose(400, 405, {0, 1});
  lose(1000, 1030, {1, 2, 3});
  lose(T - 4, T, {0, 2, 3});
  motion::motion::write_uoe_markers(path, markers);
  // The expected gaps, counted independently from the marker pattern.
  auto present = torch::isnan(markers.data).logical_not().reshape({T, 4, 3}).all(2).sum(1);
  auto missing = present < 3;
  GapStats want;
  want.frames = T;
  std::vector<std::pair<int64_t, int64_t>> runs;
  for (int64_t t = 0; t < T;) {
    if (!missing[t].item<bool>()) {
      ++t;
      continue;
    }
    int64_t e = t;
    while (e < T && missing[e].item<bool>()) ++e;
    runs.emplace_back(t, e);
    t = e;
  }
  auto expect_valid = torch::ones({T}, torch::kBool);
  std::vector<int64_t> filled;
  for (const auto& [a, e] : runs) {
    ++want.gaps;
    want.missing_frames += e - a;
    if (a > 0 && e < T && e - a <= 10) {
      ++want.filled_gaps;
      want.filled_frames += e - a;
      for (int64_t t = a; t < e; ++t) filled.push_back(t);
    } else {
      ++want.masked_gaps;
      want.masked_frames += e - a;
      expect_valid.slice(0, a, e).fill_(false);
    }
  }
  REQUIRE(want.masked_gaps >= 2);  // ours: the 30-frame and the edge gap
  REQUIRE(want.filled_frames >= 5);

  LoadConfig cfg;
  cfg.compute_features = false;
  const Corpus c = load_corpus(Layout::kUoe, root.string(), cfg);
  REQUIRE(c.scan.recordings[0].motion_source == MotionSource::kUoeMarkers);
  const Recording& r = c.recordings[0];
  REQUIRE(r.frames() == T);
  CHECK(c.gaps.frames == want.frames);
  CHECK(c.gaps.gaps == want.gaps);
  CHECK(c.gaps.missing_frames == want.missing_frames);
  CHECK(c.gaps.filled_gaps == want.filled_gaps);
  CHECK(c.gaps.filled_frames == want.filled_frames);
  CHECK(c.gaps.masked_gaps == want.masked_gaps);
  CHECK(c.gaps.masked_frames == want.masked_frames);
  CHECK(torch::equal(r.valid, expect_valid));
  CHECK(r.motion.index({r.valid.logical_not()}).abs().max().item<float>() == 0.0f);
  // Fitted frames: the generating rotation within the 0.2 mm marker noise (a few mrad).
  auto fitted = expect_valid & missing.logical_not();
  auto err = (r.motion.to(torch::kFloat64) - truth.data).norm(2, 1);
  INFO("fit error max " << err.index({fitted}).max().item<double>() << " mean "
                        << err.index({fitted}).mean().item<double>());
  CHECK(err.index({fitted}).max().item<double>() < 0.01);
  CHECK(err.index({fitted}).mean().item<double>() < 0.004);
  // Filled frames: slerp over at most 0.1 s of smooth head motion stays near the truth.
  auto fi = torch::tensor(filled, torch::kInt64);
  INFO("filled error max " << err.index_select(0, fi).max().item<double>());
  CHECK(err.index_select(0, fi).max().item<double>() < 0.02);
  fs::remove_all(root);
}

namespace {

// Replaces line `n` (1-based) of a text file.
void replace_line(const fs::path& path, int64_t n, const std::string& text) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  REQUIRE(static_cast<int64_t>(lines.size()) >= n);
  lines[n - 1] = text;
  std::ofstream out(path, std::ios::trunc);
  for (const auto& l : lines) out << l << "\n";
}

std::string load_error(Layout layout, const fs::path& root, const ScanOptions& so = {}) {
  try {
    LoadConfig cfg;
    cfg.compute_features = false;
    load_corpus(layout, root.string(), cfg, so);
  } catch (const motion::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("datagen corpora, bad input: one error naming the file, or skipped and counted",
          "[corpus][datagen][errors]") {
  ScanOptions skip_missing, skip_bad;
  skip_missing.skip_incomplete = true;
  skip_bad.skip_unreadable = true;
  LoadConfig cfg;
  cfg.compute_features = false;
  SECTION("iemocap: missing motion file, unparsable transcription") {
    const auto root = fresh("bad_iemocap");
    synth::write_corpus(root.string(), options(synth::Layout::kIemocap, 1, 3, 3.0, 71));
    const fs::path dialog = root / "Session1/dialog";
    fs::remove(dialog / "MOCAP_head/Ses01M_impro02.txt");
    CHECK_THAT(load_error(Layout::kIemocap, root), Catch::Contains("MOCAP_head/Ses01M_impro02.txt"));
    const Corpus two = load_corpus(Layout::kIemocap, root.string(), cfg, skip_missing);
    CHECK(two.recordings.size() == 2);
    REQUIRE(two.scan.skipped.size() == 1);
    CHECK(two.scan.skipped[0].first.find("Ses01M_impro02.txt") != std::string::npos);
    // A transcription line that does not parse: the file and line, even with skip_incomplete.
    replace_line(dialog / "transcriptions/Ses01F_impro03.txt", 2, "Ses01F_impro03_M000 [1.5-x]: No.");
    CHECK_THAT(load_error(Layout::kIemocap, root, skip_missing),
               Catch::Contains("transcriptions/Ses01F_impro03.txt:2"));
    // Both flags: both recordings skipped and counted, the remaining one loaded.
    ScanOptions both = skip_missing;
    both.skip_unreadable = true;
    const Corpus one = load_corpus(Layout::kIemocap, root.string(), cfg, both);
    REQUIRE(one.recordings.size() == 1);
    CHECK(one.recordings[0].id == "Ses01F_impro01");
    CHECK(one.scan.recordings.size() == 1);
    CHECK(one.scan.subjects == std::vector<std::string>{"Ses01F"});
    REQUIRE(one.scan.skipped.size() == 2);
    CHECK(one.scan.skipped[1].first.find("transcriptions/Ses01F_impro03.txt") != std::string::npos);
    CHECK(one.scan.skipped[1].second.find(":2:") != std::string::npos);
    fs::remove_all(root);
  }
  SECTION("trinity: malformed transcript JSON, audio and motion lengths that disagree") {
    const auto root = fresh("bad_trinity");
    synth::write_corpus(root.string(), options(synth::Layout::kTrinity, 1, 2, 4.0, 72));
    std::ofstream(root / "Transcripts/Recording_001.json", std::ios::trunc) << "[{\"alternatives\": [";
    CHECK_THAT(load_error(Layout::kTrinity, root), Catch::Contains("Transcripts/Recording_001.json"));
    // 4 s of motion against 6 s of audio: beyond max_length_mismatch_s = 1 s.
    const std::string wav = (root / "Audio/Recording_002.wav").string();
    auto a = motion::audio::read_audio(wav);
    a.samples = torch::cat({a.samples, torch::zeros({1, 2 * 16000})}, 1);
    motion::audio::write_audio(wav, a);
    std::ofstream(root / "Transcripts/Recording_001.json", std::ios::trunc) << "[]\n";
    const std::string e = load_error(Layout::kTrinity, root);
    CHECK_THAT(e, Catch::Contains("Audio/Recording_002.wav"));
    CHECK_THAT(e, Catch::Contains("Motion/Recording_002.bvh"));
    CHECK_THAT(e, Catch::Contains("120 frames"));  // 6 s at 20 fps
    CHECK_THAT(e, Catch::Contains("80 frames"));   // 4 s
    const Corpus one = load_corpus(Layout::kTrinity, root.string(), cfg, skip_bad);
    REQUIRE(one.recordings.size() == 1);
    CHECK(one.recordings[0].id == "Recording_001");
    REQUIRE(one.scan.skipped.size() == 1);
    CHECK(one.scan.skipped[0].second.find("Recording_002.bvh") != std::string::npos);
    // A missing BVH; and nothing left to load is an error naming the root.
    fs::remove(root / "Motion/Recording_001.bvh");
    CHECK_THAT(load_error(Layout::kTrinity, root), Catch::Contains("Motion/Recording_001.bvh"));
    ScanOptions both = skip_missing;
    both.skip_unreadable = true;
    CHECK_THAT(load_error(Layout::kTrinity, root, both), Catch::Contains("no recording could be loaded"));
    fs::remove_all(root);
  }
  SECTION("empty corpora and an unknown layout") {
    const auto root = fresh("bad_empty");
    fs::create_directories(root / "Session1/dialog/wav");
    CHECK_THAT(load_error(Layout::kIemocap, root), Catch::Contains("empty corpus"));
    fs::create_directories(root / "Audio");
    fs::create_directories(root / "Motion");
    CHECK_THAT(load_error(Layout::kTrinity, root), Catch::Contains("empty corpus"));
    CHECK_THROWS_WITH(layout_from_string("genea"), Catch::Contains("genea"));
    fs::remove_all(root);
  }
}
