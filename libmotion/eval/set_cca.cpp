#include "libmotion/eval/set_cca.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <cmath>
#include <limits>

#include "libmotion/core/error.h"

namespace motion::eval {

std::string to_string(CcaFit fit) {
  switch (fit) {
    case CcaFit::kPerSequence: return "per_sequence";
    case CcaFit::kEvaluatedSet: return "evaluated_set";
    case CcaFit::kTrainingSet: return "training_set";
  }
  return "?";
}

CcaFit cca_fit_from_string(const std::string& s) {
  if (s == "per_sequence") return CcaFit::kPerSequence;
  if (s == "evaluated_set") return CcaFit::kEvaluatedSet;
  if (s == "training_set") return CcaFit::kTrainingSet;
  throw UsageError("CCA fit '" + s + "': expected per_sequence, evaluated_set or training_set");
}

void SetCcaOptions::validate() const {
  local.validate();
  if (fit_frames < 2) throw UsageError("set_local_cca: fit_frames must be >= 2");
  if (!(reg >= 0)) throw UsageError("set_local_cca: reg must be >= 0");
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_pairs(const ViewPairs& pairs, const char* what) {
  for (const auto& [x, y] : pairs)
    if (!x.defined() || !y.defined() || x.dim() != 2 || y.dim() != 2 || x.size(0) != y.size(0))
      throw ShapeError(std::string("set_local_cca: every ") + what +
                       " pair must be X [T, dx] and Y [T, dy] with the same T");
}

// A linear CCA on the pooled frames (at most max_frames, evenly spaced); empty when there are
// no more frames than dims (note says why).
bool pooled_fit(const ViewPairs& pairs, const SetCcaOptions& o, LinearCca& cca, std::string& note) {
  if (pairs.empty()) {
    note = "no sequences to fit on";
    return false;
  }
  std::vector<torch::Tensor> xs, ys;
  for (const auto& [x, y] : pairs) {
    xs.push_back(x.to(torch::kFloat64));
    ys.push_back(y.to(torch::kFloat64));
  }
  auto x = torch::cat(xs, 0), y = torch::cat(ys, 0);
  if (x.size(0) > o.fit_frames) {
    auto idx = torch::linspace(0, static_cast<double>(x.size(0) - 1), o.fit_frames, torch::kFloat64)
                   .round()
                   .to(torch::kLong);
    x = x.index_select(0, idx);
    y = y.index_select(0, idx);
  }
  if (x.size(0) <= std::max(x.size(1), y.size(1))) {
    note = "fewer frames (" + std::to_string(x.size(0)) + ") than dims (" +
           std::to_string(std::max(x.size(1), y.size(1))) + ") to fit on";
    return false;
  }
  cca.fit(x, y, o.local.k, o.reg);
  return true;
}

}  // namespace

SetCcaResult set_local_cca(const ViewPairs& evaluated, const ViewPairs& training,
                           const SetCcaOptions& options) {
  options.validate();
  check_pairs(evaluated, "evaluated");
  check_pairs(training, "training");
  SetCcaResult r;
  LinearCca cca;
  if (options.fit != CcaFit::kPerSequence &&
      !pooled_fit(options.fit == CcaFit::kTrainingSet ? training : evaluated, options, cca, r.note)) {
    r.score = kNaN;
    return r;
  }
  double sum = 0;
  for (const auto& [x_in, y_in] : evaluated) {
    if (x_in.size(0) < options.local.window) continue;
    auto x = x_in.to(torch::kFloat64), y = y_in.to(torch::kFloat64);
    if (options.fit == CcaFit::kPerSequence) {
      if (x.size(0) <= std::max(x.size(1), y.size(1))) continue;
      auto lo = options.local;
      lo.reg = options.reg;
      sum += local_cca(x, y, lo).score;
    } else {
      sum += local_cca(cca, x, y, options.local).score;
    }
    ++r.sequences;
  }
  if (r.sequences == 0) {
    r.score = kNaN;
    if (r.note.empty())
      r.note = "no sequence has a full window of " + std::to_string(options.local.window) +
               " frames" + (options.fit == CcaFit::kPerSequence ? " and more frames than dims" : "");
  } else {
    r.score = sum / static_cast<double>(r.sequences);
  }
  return r;
}

ViewPairs time_shuffled(const ViewPairs& pairs, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  ViewPairs out;
  for (const auto& [x, y] : pairs) {
    auto perm = torch::randperm(y.size(0), gen, torch::TensorOptions().dtype(torch::kLong));
    out.emplace_back(x, y.index_select(0, perm));
  }
  return out;
}

CcaChanceResult set_local_cca_chance(const ViewPairs& evaluated, const ViewPairs& training,
                                     const SetCcaOptions& options, const CcaChanceOptions& chance) {
  if (chance.repeats < 1) throw UsageError("set_local_cca_chance: repeats must be >= 1");
  CcaChanceResult r;
  double sum = 0;
  int64_t n = 0;
  for (int64_t k = 0; k < chance.repeats; ++k) {
    const uint64_t seed = chance.seed + 0x9E3779B97F4A7C15ull * static_cast<uint64_t>(k);
    const auto ev = time_shuffled(evaluated, seed);
    const auto tr = options.fit == CcaFit::kTrainingSet ? time_shuffled(training, seed ^ 0xA5A5A5A5ull) : training;
    const double s = set_local_cca(ev, tr, options).score;
    r.scores.push_back(s);
    if (!std::isnan(s)) {
      sum += s;
      ++n;
    }
  }
  r.mean = n > 0 ? sum / static_cast<double>(n) : kNaN;
  return r;
}

}  // namespace motion::eval
