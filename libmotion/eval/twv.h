#pragma once
// Term-weighted value of predicted motion peaks against reference peaks, the thesis's own
// peak metric (thesis eq. 3.8, Table 3.5; docs/metrics.md; TWV is from NIST spoken term detection).
//
//   P_miss = 1 − N_correct / N_true
//   P_FA   = N_spurious / N_NT,   N_NT = n_tps · T_speech − N_true   (T_speech in frames)
//   β      = (C/V) · (1/Pr_term − 1)   (C/V = 0.1, Pr_term = 0.01 → β = 9.9)
//   TWV    = 1 − P_miss − β · P_FA     (1 is perfect; negative with many false alarms)
//
// Matching (the thesis gives the window and guard sizes; the exact procedure is ours):
//   * A predicted peak p can match a reference peak r when |p − r| ≤ (window − 1)/2
//     (51-frame window → ±25 frames).
//   * Matching is one-to-one: candidate pairs are taken in order of increasing |p − r| (then
//     earlier r, then earlier p), each reference and each predicted peak used at most once.
//     N_correct is the number of matched pairs.
//   * False alarms (TwvOptions::false_alarms):
//     - kEveryUnmatched (default): every unmatched predicted peak is spurious,
//       N_spurious = N_pred − N_correct. Only this counting reproduces thesis Table 3.5: with
//       the peak counts of the Fig. 3.10 captions it gives every system of a subject the same
//       N_NT (subject A: 31 reference peaks, 29 700 frames; docs/fidelity.md).
//     - kOutsideGuard: an unmatched predicted peak within ±(guard − 1)/2 frames (21 → ±10) of
//       a reference peak that is already matched is a second detection of the same movement;
//       it is counted in N_duplicate, neither correct nor spurious; the others are spurious.
//       guard = 0 counts none as a duplicate.
// With N_true = 0 P_miss is 0 (nothing to miss).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace motion::eval {

enum class FalseAlarms { kEveryUnmatched, kOutsideGuard };
std::string to_string(FalseAlarms rule);                  // "every_unmatched", "outside_guard"
FalseAlarms false_alarms_from_string(const std::string& s);  // UsageError naming both

struct TwvOptions {
  int64_t window = 51;       // frames; matches within ±(window − 1)/2
  FalseAlarms false_alarms = FalseAlarms::kEveryUnmatched;  // thesis Table 3.5's counting
  int64_t guard = 21;        // frames; kOutsideGuard: duplicates within ±(guard − 1)/2 of a matched peak
  double cost_value = 0.1;   // C/V
  double pr_term = 0.01;     // prior probability of a term (a peak) per frame
  double n_tps = 1;          // trials per second, as frames: N_NT = n_tps · T_speech − N_true
  double beta() const { return cost_value * (1.0 / pr_term - 1.0); }
  void validate() const;     // UsageError unless window ≥ 1 (odd), guard ≥ 0, 0 < pr_term < 1 …
};

struct TwvResult {
  double p_miss = 0, p_fa = 0, twv = 0, beta = 0;
  int64_t n_true = 0;       // reference peaks
  int64_t n_predicted = 0;  // predicted peaks
  int64_t n_correct = 0;    // matched pairs
  int64_t n_spurious = 0;   // false alarms (every unmatched peak, or those outside any guard)
  int64_t n_duplicate = 0;  // kOutsideGuard: unmatched peaks inside the guard of a matched peak
  double n_nt = 0;          // N_NT = n_tps · T_speech − N_true
  int64_t t_speech = 0;     // frames
  // Pairs (reference, predicted) that matched, ordered by reference frame.
  std::vector<std::pair<int64_t, int64_t>> matches;
};

// TWV of `predicted` against `reference` peak frame indices (any order; duplicates are an
// error) over T_speech frames (> N_true, else ShapeError).
TwvResult twv(const std::vector<int64_t>& reference, const std::vector<int64_t>& predicted,
              int64_t t_speech, const TwvOptions& options = {});

// TWV = 1 − p_miss − beta · p_fa.
double twv_from_rates(double p_miss, double p_fa, double beta = TwvOptions{}.beta());

}  // namespace motion::eval
