// TWV on hand-built peak streams and on the thesis's own figure (thesis eq. 3.8, Table 3.5).
#include <catch2/catch.hpp>

#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/eval/twv.h"

using motion::eval::twv;
using motion::eval::TwvOptions;

TEST_CASE("TWV by default: a 51-frame window (matches within 25 frames), beta 9.9", "[twv]") {
  // One reference peak at 100 in 1001 speech frames (N_NT = 1000). A prediction 25 frames away
  // matches; 26 frames away it is a miss and a false alarm: TWV = 1 - 1 - 9.9 / 1000.
  auto near = twv({100}, {125}, 1001);
  CHECK(near.n_correct == 1);
  CHECK(near.twv == Approx(1.0));
  auto far = twv({100}, {74}, 1001);
  CHECK(far.n_correct == 0);
  CHECK(far.n_spurious == 1);
  CHECK(far.p_miss == 1.0);
  CHECK(far.p_fa == Approx(1.0 / 1000));
  CHECK(far.twv == Approx(-9.9 / 1000).epsilon(1e-12));
  // False alarms are counted as Table 3.5 needs: every unmatched predicted peak.
  CHECK(TwvOptions{}.false_alarms == motion::eval::FalseAlarms::kEveryUnmatched);
}

TEST_CASE("TWV reproduces the thesis figure for subject A, M_MFCC", "[twv]") {
  // P_miss 0.677 and P_FA ≈ 0.005 (rounded in the table) give TWV 0.269: P_FA in
  // [0.0045, 0.0055) spans TWV 0.2685 … 0.2785 and the reported value sits inside.
  CHECK(motion::eval::twv_from_rates(0.677, 0.0055) == Approx(1 - 0.677 - 0.05445));
  CHECK(motion::eval::twv_from_rates(0.677, 0.0055) < 0.269);
  CHECK(motion::eval::twv_from_rates(0.677, 0.0045) > 0.269);
  // The same figure from counts: 1000 reference peaks, 323 matched, 5 454 false alarms in
  // 1 001 000 speech frames → P_FA = 5454/1000000.
  std::vector<int64_t> ref, pred;
  for (int64_t i = 0; i < 1000; ++i) ref.push_back(100 + i * 1000);
  for (int64_t i = 0; i < 323; ++i) pred.push_back(ref[i] + 3);
  for (int64_t i = 0; pred.size() < 323 + 5454; ++i) {
    const int64_t f = 100 + 500 + i * 150;  // far from every reference peak
    if ((f - 100) % 1000 > 60 && (f - 100) % 1000 < 940) pred.push_back(f);
  }
  auto r = twv(ref, pred, 1001000);
  CHECK(r.n_true == 1000);
  CHECK(r.n_correct == 323);
  CHECK(r.n_spurious == 5454);
  CHECK(r.p_miss == Approx(0.677));
  CHECK(r.p_fa == Approx(0.005454));
  CHECK(r.twv == Approx(0.269).margin(0.0005));
}

TEST_CASE("TWV of identical streams is 1", "[twv]") {
  std::vector<int64_t> p{10, 80, 150, 400, 401 + 60};
  auto r = twv(p, p, 1000);
  CHECK(r.twv == 1.0);
  CHECK(r.p_miss == 0.0);
  CHECK(r.p_fa == 0.0);
  CHECK(r.n_correct == 5);
  CHECK(r.n_spurious == 0);
}

TEST_CASE("TWV of a still prediction (no peaks) has P_miss 1", "[twv]") {
  auto r = twv({10, 80, 150}, {}, 1000);
  CHECK(r.p_miss == 1.0);
  CHECK(r.p_fa == 0.0);
  CHECK(r.twv == 0.0);
}

TEST_CASE("TWV shifts inside and outside the 51-frame window", "[twv]") {
  std::vector<int64_t> ref{100, 300, 500};
  SECTION("inside: +25 and −25 frames match") {
    auto r = twv(ref, {125, 275, 520}, 1000);
    CHECK(r.n_correct == 3);
    CHECK(r.twv == 1.0);
  }
  SECTION("outside: +26 frames misses and is a false alarm") {
    auto r = twv(ref, {126, 326, 526}, 1000);
    CHECK(r.n_correct == 0);
    CHECK(r.n_spurious == 3);
    CHECK(r.p_miss == 1.0);
    CHECK(r.n_nt == 997.0);
    CHECK(r.p_fa == Approx(3.0 / 997.0));
    CHECK(r.twv == Approx(1 - 1 - 9.9 * 3 / 997.0));
  }
  SECTION("one predicted peak between two references matches only one") {
    auto r = twv({100, 140}, {120}, 1000);
    CHECK(r.n_correct == 1);
    CHECK(r.p_miss == 0.5);
  }
  SECTION("nearest pairs are matched first") {
    auto r = twv({100, 140}, {118, 139}, 1000);
    REQUIRE(r.n_correct == 2);
    CHECK(r.matches[0] == std::make_pair<int64_t, int64_t>(100, 118));
    CHECK(r.matches[1] == std::make_pair<int64_t, int64_t>(140, 139));
  }
}

TEST_CASE("TWV guard: a second detection near a matched peak is not a false alarm", "[twv]") {
  TwvOptions guarded;
  guarded.false_alarms = motion::eval::FalseAlarms::kOutsideGuard;
  auto r = twv({100}, {100, 110, 111}, 1000, guarded);
  CHECK(r.n_correct == 1);
  CHECK(r.n_duplicate == 1);   // 110 is within ±10
  CHECK(r.n_spurious == 1);    // 111 is not
  TwvOptions no_guard = guarded;
  no_guard.guard = 0;
  auto g = twv({100}, {100, 110, 111}, 1000, no_guard);
  CHECK(g.n_duplicate == 0);
  CHECK(g.n_spurious == 2);
  // The default (thesis) counting: both unmatched peaks are false alarms.
  auto d = twv({100}, {100, 110, 111}, 1000);
  CHECK(d.n_duplicate == 0);
  CHECK(d.n_spurious == 2);
}

TEST_CASE("TWV counting reproduces Table 3.5, subject A, M_MFCC, from the Fig. 3.10 counts", "[twv]") {
  // Fig. 3.10's caption: 31 reference peaks, 172 predicted by M_MFCC. Table 3.5: P_miss 0.677
  // = 21/31 (10 matched), P_FA 0.00545 = 162/29 700 (every unmatched predicted peak a false
  // alarm, N_NT = T_speech − N_true = 29 700), TWV = 1 − 21/31 − 9.9·162/29 700 = 0.2686.
  // Hand-built: references every 950 frames from 500; 10 detected 2 frames late; 5 second
  // detections 8 frames after a detected reference (inside the 21-frame guard); 157 peaks at
  // least 100 frames from any reference.
  std::vector<int64_t> ref, pred;
  for (int64_t i = 0; i < 31; ++i) ref.push_back(500 + 950 * i);
  for (int64_t i = 0; i < 10; ++i) pred.push_back(ref[i] + 2);
  for (int64_t i = 0; i < 5; ++i) pred.push_back(ref[i] + 8);
  for (int64_t i = 0; i < 31; ++i)
    for (int64_t off : {100, 250, 400, 550, 700}) pred.push_back(ref[i] + off);
  pred.push_back(ref[0] + 850);  // 100 frames before the next reference
  pred.push_back(ref[1] + 850);
  REQUIRE(pred.size() == 172);
  const int64_t t_speech = 29700 + 31;
  auto r = twv(ref, pred, t_speech);
  CHECK(r.n_true == 31);
  CHECK(r.n_correct == 10);
  CHECK(r.n_spurious == 162);
  CHECK(r.n_nt == 29700.0);
  CHECK(r.p_miss == Approx(0.677).margin(0.0005));
  CHECK(r.p_fa == Approx(0.00545).margin(0.000005));
  CHECK(r.twv == Approx(0.269).margin(0.0005));
  // The guarded counting exempts the 5 second detections and no longer gives the table's P_FA.
  TwvOptions guarded;
  guarded.false_alarms = motion::eval::FalseAlarms::kOutsideGuard;
  auto g = twv(ref, pred, t_speech, guarded);
  CHECK(g.n_duplicate == 5);
  CHECK(g.n_spurious == 157);
  CHECK(g.p_fa == Approx(157.0 / 29700.0));
  CHECK(g.twv == Approx(1 - 21.0 / 31 - 9.9 * 157 / 29700));  // 0.2702: not the table's 0.269
  CHECK(g.twv > 0.2695);
  CHECK(motion::eval::false_alarms_from_string("outside_guard") == motion::eval::FalseAlarms::kOutsideGuard);
  CHECK(motion::eval::to_string(motion::eval::FalseAlarms::kEveryUnmatched) == "every_unmatched");
  CHECK_THROWS_AS(motion::eval::false_alarms_from_string("guard"), motion::UsageError);
}

TEST_CASE("TWV refuses bad input", "[twv]") {
  CHECK_THROWS_AS(twv({1, 2, 3}, {}, 3), motion::ShapeError);       // N_NT = 0
  CHECK_THROWS_AS(twv({1, 1}, {}, 100), motion::ShapeError);        // duplicate frames
  TwvOptions even;
  even.window = 50;
  CHECK_THROWS_AS(twv({1}, {}, 100, even), motion::UsageError);
}
