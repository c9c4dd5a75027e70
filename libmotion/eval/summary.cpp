#include "libmotion/eval/summary.h"

#include <cmath>

#include "libmotion/core/error.h"

namespace motion::eval {

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

Summary summarise(const std::vector<Evaluation>& evals, const std::vector<double>& mse) {
  if (!mse.empty() && mse.size() != evals.size())
    throw UsageError("summarise: " + std::to_string(mse.size()) + " MSE values for " +
                     std::to_string(evals.size()) + " evaluations");
  std::vector<double> nmse, cca, speed, acc, jerk, r_speed, r_acc, r_jerk, h_speed, h_acc, h_jerk, mae, beat, r_beat;
  std::vector<TwvResult> twvs;
  for (const auto& e : evals) {
    nmse.push_back(e.nmse.nmse);
    if (e.local_cca) cca.push_back(e.local_cca->score);
    twvs.push_back(e.twv);
    speed.push_back(e.kinematics.pred.velocity.mean);
    acc.push_back(e.kinematics.pred.acceleration.mean);
    jerk.push_back(e.kinematics.pred.jerk.mean);
    r_speed.push_back(e.kinematics.ref.velocity.mean);
    r_acc.push_back(e.kinematics.ref.acceleration.mean);
    r_jerk.push_back(e.kinematics.ref.jerk.mean);
    h_speed.push_back(e.kinematics.hellinger_speed);
    h_acc.push_back(e.kinematics.hellinger_acceleration);
    h_jerk.push_back(e.kinematics.hellinger_jerk);
    if (e.position_error) mae.push_back(e.position_error->mae);
    if (e.beat_pred && e.beat_pred->score) beat.push_back(*e.beat_pred->score);
    if (e.beat_ref && e.beat_ref->score) r_beat.push_back(*e.beat_ref->score);
  }
  Summary s;
  s.sequences = static_cast<int64_t>(evals.size());
  s.nmse = mean_of(nmse);
  s.local_cca = mean_of(cca);
  s.mse = mean_of(mse);
  if (!twvs.empty()) s.twv = pool_twv(twvs);
  s.speed = mean_of(speed);
  s.acceleration = mean_of(acc);
  s.jerk = mean_of(jerk);
  s.speed_ref = mean_of(r_speed);
  s.acceleration_ref = mean_of(r_acc);
  s.jerk_ref = mean_of(r_jerk);
  s.hellinger_speed = mean_of(h_speed);
  s.hellinger_acceleration = mean_of(h_acc);
  s.hellinger_jerk = mean_of(h_jerk);
  s.mae = mean_of(mae);
  s.beat_alignment = mean_of(beat);
  s.beat_alignment_ref = mean_of(r_beat);
  return s;
}

nlohmann::json Summary::to_json() const {
  return {{"sequences", sequences},
          {"nmse", nmse},
          {"local_cca", local_cca},
          {"mse", mse},
          {"twv", {{"p_miss", twv.p_miss}, {"p_fa", twv.p_fa}, {"twv", twv.twv}, {"n_true", twv.n_true},
                   {"n_correct", twv.n_correct}, {"n_spurious", twv.n_spurious}}},
          {"speed", speed},
          {"acceleration", acceleration},
          {"jerk", jerk},
          {"speed_ref", speed_ref},
          {"acceleration_ref", acceleration_ref},
          {"jerk_ref", jerk_ref},
          {"hellinger_speed", hellinger_speed},
          {"hellinger_acceleration", hellinger_acceleration},
          {"hellinger_jerk", hellinger_jerk},
          {"mae", mae},
          {"beat_alignment", beat_alignment},
          {"beat_alignment_ref", beat_alignment_ref}};
}

}  // namespace motion::eval
