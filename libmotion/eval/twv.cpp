#include "libmotion/eval/twv.h"

#include <algorithm>
#include <cstdlib>
#include <set>
#include <string>
#include <tuple>

#include "libmotion/core/error.h"

namespace motion::eval {

void TwvOptions::validate() const {
  if (window < 1 || window % 2 == 0) throw UsageError("twv: window must be an odd number of frames >= 1");
  if (guard < 0) throw UsageError("twv: guard must be >= 0 frames");
  if (guard > 0 && guard % 2 == 0) throw UsageError("twv: guard must be 0 or an odd number of frames");
  if (!(cost_value > 0)) throw UsageError("twv: C/V must be > 0");
  if (!(pr_term > 0 && pr_term < 1)) throw UsageError("twv: Pr_term must be in (0, 1)");
  if (!(n_tps > 0)) throw UsageError("twv: n_tps must be > 0");
}

std::string to_string(FalseAlarms rule) {
  return rule == FalseAlarms::kEveryUnmatched ? "every_unmatched" : "outside_guard";
}

FalseAlarms false_alarms_from_string(const std::string& s) {
  if (s == "every_unmatched") return FalseAlarms::kEveryUnmatched;
  if (s == "outside_guard") return FalseAlarms::kOutsideGuard;
  throw UsageError("twv: false alarms '" + s + "': expected every_unmatched or outside_guard");
}

double twv_from_rates(double p_miss, double p_fa, double beta) { return 1.0 - p_miss - beta * p_fa; }

namespace {
std::vector<int64_t> sorted_unique(std::vector<int64_t> v, const char* what) {
  std::sort(v.begin(), v.end());
  if (std::adjacent_find(v.begin(), v.end()) != v.end())
    throw ShapeError(std::string("twv: duplicate frame in the ") + what + " peaks");
  return v;
}
}  // namespace

TwvResult twv(const std::vector<int64_t>& reference_in, const std::vector<int64_t>& predicted_in,
              int64_t t_speech, const TwvOptions& options) {
  options.validate();
  const auto ref = sorted_unique(reference_in, "reference");
  const auto pred = sorted_unique(predicted_in, "predicted");
  TwvResult r;
  r.beta = options.beta();
  r.n_true = static_cast<int64_t>(ref.size());
  r.n_predicted = static_cast<int64_t>(pred.size());
  r.t_speech = t_speech;
  r.n_nt = options.n_tps * static_cast<double>(t_speech) - static_cast<double>(r.n_true);
  if (!(r.n_nt > 0))
    throw ShapeError("twv: N_NT = n_tps*T_speech - N_true = " + std::to_string(r.n_nt) +
                     " must be > 0 (T_speech = " + std::to_string(t_speech) + " frames, " +
                     std::to_string(r.n_true) + " reference peaks)");

  const int64_t half = (options.window - 1) / 2;
  // Candidate pairs within the window; both lists are sorted, so a sliding start suffices.
  std::vector<std::tuple<int64_t, size_t, size_t>> pairs;  // (distance, ref idx, pred idx)
  size_t start = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    while (start < pred.size() && pred[start] < ref[i] - half) ++start;
    for (size_t j = start; j < pred.size() && pred[j] <= ref[i] + half; ++j)
      pairs.emplace_back(std::llabs(pred[j] - ref[i]), i, j);
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<char> ref_used(ref.size(), 0), pred_used(pred.size(), 0);
  for (const auto& [d, i, j] : pairs) {
    if (ref_used[i] || pred_used[j]) continue;
    ref_used[i] = pred_used[j] = 1;
    r.matches.emplace_back(ref[i], pred[j]);
  }
  std::sort(r.matches.begin(), r.matches.end());
  r.n_correct = static_cast<int64_t>(r.matches.size());

  const int64_t guard_half =
      options.false_alarms == FalseAlarms::kOutsideGuard && options.guard > 0 ? (options.guard - 1) / 2 : -1;
  std::vector<int64_t> matched_refs;
  for (const auto& m : r.matches) matched_refs.push_back(m.first);
  for (size_t j = 0; j < pred.size(); ++j) {
    if (pred_used[j]) continue;
    bool duplicate = false;
    if (guard_half >= 0) {
      auto it = std::lower_bound(matched_refs.begin(), matched_refs.end(), pred[j] - guard_half);
      duplicate = it != matched_refs.end() && *it <= pred[j] + guard_half;
    }
    if (duplicate) ++r.n_duplicate; else ++r.n_spurious;
  }
  r.p_miss = r.n_true > 0 ? 1.0 - static_cast<double>(r.n_correct) / static_cast<double>(r.n_true) : 0.0;
  r.p_fa = static_cast<double>(r.n_spurious) / r.n_nt;
  r.twv = twv_from_rates(r.p_miss, r.p_fa, r.beta);
  return r;
}

}  // namespace motion::eval
