#pragma once
// One summary of a system's evaluations over several recordings (or segments): the mean of each
// per-recording metric of eval::evaluate (NMSE, local CCA — thesis eq. 3.7 —, kinematics and
// their histogram distances, position error, beat alignment) and the TWV of the peaks pooled over recordings
// (thesis Table 3.5: counts summed, then P_miss, P_FA and TWV), plus the mean of an optional
// extra per-recording MSE (thesis Table 5.3: MSE of standardised motion). What the chapter
// recipes put into results.json for every system, part and filter.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <vector>

#include "libmotion/eval/evaluate.h"

namespace motion::eval {

struct Summary {
  int64_t sequences = 0;  // evaluations summarised
  double nmse = 0, local_cca = 0;  // means; local CCA over the recordings that have a score
  double mse = 0;                  // mean of the extra MSE given to summarise (NaN if none)
  TwvResult twv;                   // pooled (zero counts when there are no evaluations)
  // Kinematics (thesis Fig. 4.4; GENEA-style): mean speed, acceleration and jerk of the
  // prediction and of the reference, and the Hellinger distances of their histograms.
  double speed = 0, acceleration = 0, jerk = 0;
  double speed_ref = 0, acceleration_ref = 0, jerk_ref = 0;
  double hellinger_speed = 0, hellinger_acceleration = 0, hellinger_jerk = 0;
  double mae = 0;  // mean absolute position error (NaN unless the streams were positions)
  // Beat alignment of the prediction's and the reference's kinematic beats with the speech
  // onsets (docs/metrics.md), means over the evaluations that have a score (NaN for none).
  double beat_alignment = 0, beat_alignment_ref = 0;

  // {sequences, nmse, local_cca, mse, twv: {p_miss, p_fa, twv, n_true, n_correct, n_spurious},
  //  speed, acceleration, jerk, speed_ref, acceleration_ref, jerk_ref, hellinger_speed,
  //  hellinger_acceleration, hellinger_jerk, mae, beat_alignment, beat_alignment_ref}; NaN is
  //  written as null.
  nlohmann::json to_json() const;
  // The inverse of to_json (null is NaN; the TWV's other fields are zero); a missing key or a
  // value of the wrong type is a UsageError naming the key.
  static Summary from_json(const nlohmann::json& j);
};

// Means over `evals` (NaN for a metric no evaluation has); `mse`, when given, one value per
// evaluation (UsageError otherwise).
Summary summarise(const std::vector<Evaluation>& evals, const std::vector<double>& mse = {});

// A system's summary over subjects (thesis ch. 4's "mean over subjects" rows, Tables 4.2–4.4):
// each metric the mean of the per-subject summaries that have it (NaN where none has it), TWV's
// P_miss, P_FA and TWV likewise; `sequences` and the TWV's peak counts are summed.
Summary mean_over(const std::vector<Summary>& per_subject);

// Mean of a list of numbers (NaN for none).
double mean_of(const std::vector<double>& v);

}  // namespace motion::eval
