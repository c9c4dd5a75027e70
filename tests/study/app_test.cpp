// The study's definition, storage and web app without a network: plans, durability of submitted
// pages, and the security rules of docs/study.md (nothing reveals a condition, no file outside
// the study's pages, no rating outside 0..100, no page twice).
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <fstream>
#include <regex>
#include <set>

#include "common/scratch_dir.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/study/app.h"
#include "libmotion/study/definition.h"
#include "libmotion/study/store.h"

namespace st = motion::study;
using ::motion::testing::ScratchDir;

namespace {

const std::vector<std::string> kConditions = {"ground_truth", "anchor", "M_AE", "MR2_AE"};

// Two clips of 1 s: a tone and head motion (time, rx, ry, rz) at 20 fps per condition.
std::string make_study(const ScratchDir& dir, const std::string& extra = "") {
  std::string yaml =
      "study: unit\ntitle: Unit study\nseed: 3\nconsent: Consent text\ninstructions: Rate the samples\n"
      "mushra:\n  question: How appropriate?\n  conditions: [ground_truth, anchor, M_AE, MR2_AE]\n"
      "  duplicate: ground_truth\n  pairs: [[M_AE, MR2_AE]]\n"
      "ab:\n  question: Which is more natural?\n  pairs: [[M_AE, MR2_AE]]\n" + extra + "clips:\n";
  for (int c = 0; c < 2; ++c) {
    const std::string id = "clip" + std::to_string(c);
    std::filesystem::create_directories(dir.path() / id);
    auto t = torch::arange(4000, torch::kFloat32) / 4000;
    motion::audio::write_audio(dir.str(id + "/audio.wav"), {(0.3 * torch::sin(2 * M_PI * 220 * t)).unsqueeze(0), 4000});
    yaml += "  - id: " + id + "\n    subject: A\n    audio: " + id + "/audio.wav\n    reference: " + id +
            "/ref.csv\n    motion:\n";
    for (size_t k = 0; k <= kConditions.size(); ++k) {
      const std::string name = k < kConditions.size() ? kConditions[k] : "ref";
      auto time = torch::arange(20, torch::kFloat64).unsqueeze(1) / 20;
      auto rot = 0.1 * torch::sin(time * (1 + static_cast<double>(k)) + c).repeat({1, 3});
      motion::core::write_csv(dir.str(id + "/" + name + ".csv"), torch::cat({time, rot}, 1), {"time", "rx", "ry", "rz"});
      if (k < kConditions.size()) yaml += "      " + name + ": " + id + "/" + name + ".csv\n";
    }
  }
  std::ofstream(dir.str("study.yaml")) << yaml;
  return dir.str("study.yaml");
}

st::HttpResponse get(st::StudyApp& app, const std::string& target) { return app.handle({"GET", target, ""}); }
st::HttpResponse post(st::StudyApp& app, const std::string& target, const std::string& body) {
  return app.handle({"POST", target, body});
}

std::string token_of(const st::HttpResponse& r) {
  std::smatch m;
  REQUIRE(std::regex_search(r.location, m, std::regex("/r/([0-9a-f]{32})/")));
  return m[1];
}

}  // namespace

TEST_CASE("load_study: names the file, line and key of a mistake", "[study]") {
  ScratchDir dir("study_load");
  const auto path = make_study(dir);
  const auto s = st::load_study(path);
  CHECK(s.clips.size() == 2);
  CHECK(s.mushra.conditions == kConditions);
  auto expect = [&](const std::string& from, const std::string& to, const std::string& needle) {
    std::ifstream in(path);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find(from);
    REQUIRE(at != std::string::npos);
    text.replace(at, from.size(), to);
    std::ofstream(dir.str("bad.yaml")) << text;
    try {
      st::load_study(dir.str("bad.yaml"));
      FAIL("no error for " << to);
    } catch (const motion::ConfigError& e) {
      INFO(e.what());
      CHECK(std::string(e.what()).find(dir.str("bad.yaml") + ":") == 0);
      CHECK(std::string(e.what()).find(needle) != std::string::npos);
    }
  };
  expect("pairs: [[M_AE, MR2_AE]]\nab", "pairs: [[M_AE, M_CCCAE]]\nab", "mushra.pairs");
  expect("duplicate: ground_truth", "duplicate: M_X", "mushra.duplicate");
  expect("clip1/M_AE.csv", "clip1/missing.csv", "no such file");
  expect("title:", "titel:", "titel");
  expect("id: clip1", "id: clip0", "defined twice");
  expect("id: clip1", "id: ../x", "not a name");
}

TEST_CASE("plan_pages: every condition once per MUSHRA page plus the duplicate, orders differ by rater", "[study]") {
  ScratchDir dir("study_plan");
  const auto s = st::load_study(make_study(dir));
  const auto a = st::plan_pages(s, "aaaa"), b = st::plan_pages(s, "bbbb");
  REQUIRE(a.size() == 4);  // 2 MUSHRA pages, 2 clips x 1 A/B pair
  std::set<std::string> shown(a[0].shown.begin(), a[0].shown.end());
  const std::set<std::string> want = {"ground_truth", "ground_truth~duplicate", "anchor", "M_AE", "MR2_AE"};
  CHECK(shown == want);
  CHECK(a[2].kind == st::PagePlan::Kind::kAb);
  CHECK(st::plan_pages(s, "aaaa")[0].shown == a[0].shown);  // deterministic per token
  bool differ = false;
  for (int k = 0; k < 20 && !differ; ++k) differ = st::plan_pages(s, "r" + std::to_string(k))[0].shown != a[0].shown;
  CHECK(differ);
}

TEST_CASE("draw_clips: seeded, inside segments, non-overlapping, lengths in range", "[study]") {
  const std::vector<int64_t> seg = {3000, 500, 2500};
  const auto w = st::draw_clips(seg, 4, 800, 1200, 11);
  REQUIRE(w.size() == 4);
  for (size_t i = 0; i < w.size(); ++i) {
    CHECK(w[i].segment != 1);  // shorter than 800 frames
    CHECK(w[i].length >= 800);
    CHECK(w[i].length <= 1200);
    CHECK(w[i].start + w[i].length <= seg[static_cast<size_t>(w[i].segment)]);
    if (i > 0 && w[i].segment == w[i - 1].segment) CHECK(w[i - 1].start + w[i - 1].length <= w[i].start);
  }
  const auto again = st::draw_clips(seg, 4, 800, 1200, 11);
  CHECK(again[3].start == w[3].start);
  CHECK_THROWS_AS(st::draw_clips(seg, 7, 800, 1200, 11), motion::ShapeError);  // 7 x 800 > 5500 frames
}

TEST_CASE("Store: a submitted page survives closing the database; no page twice", "[study]") {
  ScratchDir dir("study_store");
  const auto s = st::load_study(make_study(dir));
  std::string token;
  {
    st::Store store(dir.str("a.sqlite"));
    token = store.new_rater(s);
    CHECK(store.next_page(token) == 0);
    store.submit_mushra(token, 0, {100, 20, 30, 40, 100});
    CHECK_THROWS_AS(store.submit_mushra(token, 0, {100, 20, 30, 40, 100}), motion::UsageError);
    CHECK_THROWS_AS(store.submit_mushra(token, 1, {100, 20, 30, 40, 101}), motion::UsageError);
    CHECK_THROWS_AS(store.submit_mushra(token, 1, {100, 20, 30, 40}), motion::UsageError);
    CHECK_THROWS_AS(store.submit_mushra(token, 7, {100, 20, 30, 40, 50}), motion::UsageError);
    CHECK_THROWS_AS(store.submit_ab(token, 1, "left", true), motion::UsageError);  // page 1 is MUSHRA
    CHECK_THROWS_AS(store.submit_ab("0123", 2, "left", true), motion::UsageError);
  }
  st::Store again(dir.str("a.sqlite"));
  CHECK(again.next_page(token) == 1);
  const auto plan = again.plan(token);
  const auto rows = again.answers();
  REQUIRE(rows.size() == 5);
  const std::vector<double> entered = {100, 20, 30, 40, 100};
  for (size_t i = 0; i < 5; ++i) {
    CHECK(rows[i].condition == plan[0].shown[i]);
    CHECK(rows[i].score == entered[i]);
  }
  again.submit_mushra(token, 1, {0, 0, 100, 0, 0});
  again.submit_ab(token, 2, "left", true);
  CHECK_THROWS_AS(again.submit_ab(token, 3, "none", false), motion::UsageError);
  again.submit_ab(token, 3, "right", false);
  const auto all = again.answers();
  REQUIRE(all.size() == 12);
  CHECK(all[10].choice == (plan[2].shown[0] == plan[2].pair.first ? "a" : "b"));
  CHECK(all[11].choice == (plan[3].shown[1] == plan[3].pair.first ? "a" : "b"));
  CHECK(again.completion_code(token) == again.completion_code(token));
  // CSV round trip and its errors.
  st::write_answers_csv(dir.str("answers.csv"), all);
  const auto back = st::read_answers_csv(dir.str("answers.csv"));
  REQUIRE(back.size() == all.size());
  CHECK(back[4].score == all[4].score);
  CHECK(back[11].left == all[11].left);
  std::ofstream(dir.str("bad.csv")) << "rater,kind,page,clip,condition,score,condition_b,left,choice\nx,mushra,0,c,M,101,,,\n";
  CHECK_THROWS_WITH(st::read_answers_csv(dir.str("bad.csv")), Catch::Contains("bad.csv:2:"));
}

TEST_CASE("StudyApp: a rater's whole session, and the security rules", "[study]") {
  ScratchDir dir("study_app");
  auto s = st::load_study(make_study(dir));
  CHECK_THROWS_AS(st::StudyApp(s), motion::IoError);  // pages not built
  CHECK(st::build_pages(s) == 2 * 4 + 2);
  CHECK(st::build_pages(s) == 0);  // kept
  st::StudyApp app(s);
  CHECK(get(app, "/").status == 200);
  CHECK(post(app, "/start", "").status == 400);  // no consent
  const auto started = post(app, "/start", "consent=yes");
  REQUIRE(started.status == 303);
  const std::string token = token_of(started);
  const std::string base = "/r/" + token + "/page/";

  // Nothing a rater receives names a condition or the study's files.
  std::vector<std::string> bodies;
  auto p0 = get(app, base + "0");
  REQUIRE(p0.status == 200);
  bodies.push_back(p0.body);
  std::smatch m;
  std::string rest = p0.body;
  std::vector<std::string> frames;
  while (std::regex_search(rest, m, std::regex("src=\"(/stimulus/[0-9a-f]{32}\\.html)\""))) {
    frames.push_back(m[1]);
    rest = m.suffix();
  }
  REQUIRE(frames.size() == 6);  // the reference and 5 samples (4 conditions + the duplicate)
  for (const auto& f : frames) {
    const auto r = get(app, f);
    CHECK(r.status == 200);
    bodies.push_back(r.body);
  }
  for (const auto& b : bodies)
    for (const auto& c : kConditions) {
      INFO(c);
      CHECK(b.find(c) == std::string::npos);
    }

  // Path traversal and other files: refused.
  for (const std::string& t : std::vector<std::string>{"/stimulus/../study.yaml", "/stimulus/..%2fstudy.yaml", "/stimulus/%2e%2e/private/pages.json",
                              "/private/pages.json", "/pages/../study.yaml", "/answers.sqlite", "/stimulus/study.yaml",
                              "/stimulus/" + std::string(32, 'a') + ".html", "/r/" + token + "/../../study.yaml"})
    CHECK(get(app, t).status == 404);

  // Ratings: out of range, missing, non-numeric, no 100, unknown page, unknown token.
  CHECK(post(app, base + "0", "s0=101&s1=0&s2=0&s3=0&s4=100").status == 400);
  CHECK(post(app, base + "0", "s0=-1&s1=0&s2=0&s3=0&s4=100").status == 400);
  CHECK(post(app, base + "0", "s0=1e2&s1=0&s2=0&s3=0&s4=100").status == 400);
  CHECK(post(app, base + "0", "s0=50&s1=0&s2=0&s3=0").status == 400);
  CHECK(post(app, base + "0", "s0=50&s1=0&s2=0&s3=0&s4=99").status == 400);
  CHECK(post(app, base + "9", "s0=50&s1=0&s2=0&s3=0&s4=100").status == 404);
  CHECK(post(app, "/r/" + std::string(32, '0') + "/page/0", "s0=100&s1=0&s2=0&s3=0&s4=0").status == 404);
  CHECK(app.store().answers().empty());
  // A page ahead of the next one redirects back to it.
  CHECK(get(app, base + "2").status == 303);

  CHECK(post(app, base + "0", "s0=100&s1=10&s2=20&s3=30&s4=40").status == 303);
  CHECK(post(app, base + "0", "s0=100&s1=10&s2=20&s3=30&s4=40").status == 409);  // twice
  CHECK(get(app, base + "0").status == 409);
  CHECK(post(app, base + "1", "s0=0&s1=100&s2=0&s3=0&s4=0").status == 303);
  CHECK(post(app, base + "2", "choice=middle").status == 400);
  CHECK(post(app, base + "2", "choice=left").status == 303);
  CHECK(get(app, "/r/" + token + "/done").status == 303);  // not finished
  CHECK(post(app, base + "3", "choice=none").status == 303);
  const auto done = get(app, "/r/" + token + "/done");
  CHECK(done.status == 200);
  CHECK(std::regex_search(done.body, std::regex("id=\"code\">[0-9a-f]{8}<")));
  CHECK(app.store().answers().size() == 12);
}
