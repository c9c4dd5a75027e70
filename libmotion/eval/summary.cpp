#include "libmotion/eval/summary.h"

#include <cmath>
#include <string>
#include <utility>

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

namespace {

// The summary's per-recording means, by their results.json key (the TWV and counts aside).
const std::vector<std::pair<const char*, double Summary::*>>& mean_fields() {
  static const std::vector<std::pair<const char*, double Summary::*>> f = {
      {"nmse", &Summary::nmse},
      {"local_cca", &Summary::local_cca},
      {"mse", &Summary::mse},
      {"speed", &Summary::speed},
      {"acceleration", &Summary::acceleration},
      {"jerk", &Summary::jerk},
      {"speed_ref", &Summary::speed_ref},
      {"acceleration_ref", &Summary::acceleration_ref},
      {"jerk_ref", &Summary::jerk_ref},
      {"hellinger_speed", &Summary::hellinger_speed},
      {"hellinger_acceleration", &Summary::hellinger_acceleration},
      {"hellinger_jerk", &Summary::hellinger_jerk},
      {"mae", &Summary::mae},
      {"beat_alignment", &Summary::beat_alignment},
      {"beat_alignment_ref", &Summary::beat_alignment_ref}};
  return f;
}

}  // namespace

Summary Summary::from_json(const nlohmann::json& j) {
  auto num = [](const nlohmann::json& o, const char* key) {
    if (!o.is_object() || !o.contains(key)) throw UsageError(std::string("summary: missing key '") + key + "'");
    const auto& v = o.at(key);
    if (v.is_null()) return std::nan("");
    if (!v.is_number()) throw UsageError(std::string("summary: key '") + key + "' is not a number");
    return v.get<double>();
  };
  auto count = [&](const nlohmann::json& o, const char* key) {
    const double v = num(o, key);
    if (!(v >= 0) || v != std::floor(v)) throw UsageError(std::string("summary: key '") + key + "' is not a count");
    return static_cast<int64_t>(v);
  };
  Summary s;
  s.sequences = count(j, "sequences");
  if (!j.is_object() || !j.contains("twv")) throw UsageError("summary: missing key 'twv'");
  const auto& t = j.at("twv");
  s.twv.p_miss = num(t, "p_miss");
  s.twv.p_fa = num(t, "p_fa");
  s.twv.twv = num(t, "twv");
  s.twv.n_true = count(t, "n_true");
  s.twv.n_correct = count(t, "n_correct");
  s.twv.n_spurious = count(t, "n_spurious");
  for (const auto& [key, field] : mean_fields()) s.*field = num(j, key);
  return s;
}

Summary mean_over(const std::vector<Summary>& per_subject) {
  // The mean of one value over the summaries where it is a number.
  auto mean = [&](auto get) {
    std::vector<double> v;
    for (const auto& s : per_subject)
      if (!std::isnan(get(s))) v.push_back(get(s));
    return mean_of(v);
  };
  Summary m;
  for (const auto& s : per_subject) {
    m.sequences += s.sequences;
    m.twv.n_true += s.twv.n_true;
    m.twv.n_correct += s.twv.n_correct;
    m.twv.n_spurious += s.twv.n_spurious;
  }
  m.twv.p_miss = mean([](const Summary& s) { return s.twv.p_miss; });
  m.twv.p_fa = mean([](const Summary& s) { return s.twv.p_fa; });
  m.twv.twv = mean([](const Summary& s) { return s.twv.twv; });
  for (const auto& key_field : mean_fields()) {
    const auto f = key_field.second;
    m.*f = mean([f](const Summary& s) { return s.*f; });
  }
  return m;
}

}  // namespace motion::eval
