#include "libmotion/eval/evaluate.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"

namespace motion::eval {

void EvalOptions::validate() const {
  if (!(fps > 0) || !std::isfinite(fps)) throw UsageError("eval: fps must be > 0");
  local_cca.validate();
  twv.validate();
  if (joint_dims < 0) throw UsageError("eval: joint_dims must be >= 0");
  if (histogram_bins < 1) throw UsageError("eval: histogram_bins must be >= 1");
  if (fgd_chunk < 1) throw UsageError("eval: fgd_chunk must be >= 1");
  if (fgd_hop < 0) throw UsageError("eval: fgd_hop must be >= 0");
  beat.validate();
  if (genea) genea->validate();
}

namespace {

int64_t hop_for(int64_t hop, int64_t chunk) { return hop > 0 ? hop : std::max<int64_t>(1, chunk / 2); }

void check_chunks(const torch::Tensor& f, int64_t frames, int64_t chunk, int64_t hop, const char* what) {
  if (f.size(0) < 2)
    throw ShapeError(std::string("eval: ") + what + " needs at least 2 chunks; " + std::to_string(frames) +
                     " frames give " + std::to_string(f.size(0)) + " of " + std::to_string(chunk) +
                     " frames at hop " + std::to_string(hop));
}

}  // namespace

std::vector<int64_t> rotation_columns(const std::vector<std::string>& columns, int64_t dims) {
  std::vector<int64_t> idx;
  for (const char* n : {"rx", "ry", "rz"}) {
    auto it = std::find(columns.begin(), columns.end(), n);
    if (it == columns.end()) break;
    idx.push_back(static_cast<int64_t>(it - columns.begin()));
  }
  if (idx.size() == 3) return idx;
  if (dims == 3) return {0, 1, 2};
  return {};
}

TwvResult pool_twv(const std::vector<TwvResult>& parts, const TwvOptions& options) {
  if (parts.empty()) throw ShapeError("pool_twv: no TWV results");
  if (parts.size() == 1) return parts[0];
  TwvResult r;
  r.beta = options.beta();
  for (const auto& p : parts) {
    r.n_true += p.n_true;
    r.n_predicted += p.n_predicted;
    r.n_correct += p.n_correct;
    r.n_spurious += p.n_spurious;
    r.n_duplicate += p.n_duplicate;
    r.n_nt += p.n_nt;
    r.t_speech += p.t_speech;
  }
  r.p_miss = r.n_true > 0 ? 1.0 - static_cast<double>(r.n_correct) / static_cast<double>(r.n_true) : 0.0;
  r.p_fa = static_cast<double>(r.n_spurious) / r.n_nt;
  r.twv = twv_from_rates(r.p_miss, r.p_fa, r.beta);
  return r;
}

Evaluation evaluate(const torch::Tensor& ref_in, const torch::Tensor& pred_in,
                    const std::vector<std::string>& columns, const torch::Tensor& speaking,
                    const EvalOptions& options) {
  options.validate();
  auto ref = as_frames(ref_in, "eval");
  auto pred = as_frames(pred_in, "eval");
  check_same_shape(ref, pred, "eval");
  Evaluation e;
  e.frames = ref.size(0);
  e.dims = ref.size(1);
  e.fps = options.fps;
  if (!columns.empty() && static_cast<int64_t>(columns.size()) != e.dims)
    throw ShapeError("eval: " + std::to_string(columns.size()) + " column names for " + std::to_string(e.dims) +
                     " columns");
  if (ref.isnan().any().item<bool>() || pred.isnan().any().item<bool>())
    throw ShapeError("eval: the streams contain NaN");
  torch::Tensor mask = speaking.defined() && speaking.numel() > 0 ? speaking.to(torch::kBool).reshape({-1})
                                                                   : torch::ones({e.frames}, torch::kBool);
  if (mask.size(0) != e.frames)
    throw ShapeError("eval: speaking mask has " + std::to_string(mask.size(0)) + " frames, the streams " +
                     std::to_string(e.frames));
  e.speaking_frames = mask.sum().item<int64_t>();

  e.nmse = nmse(ref, pred);
  if (e.frames >= options.local_cca.window) {
    e.local_cca = local_cca(ref, pred, options.local_cca);
  } else {
    e.local_cca_note = "fewer frames (" + std::to_string(e.frames) + ") than one local-CCA window (" +
                       std::to_string(options.local_cca.window) + ")";
  }

  const auto rot = rotation_columns(columns, e.dims);
  e.rotation_vector = !rot.empty();
  const bool angle = options.peaks == PeakSignal::kAngle ||
                     (options.peaks == PeakSignal::kAuto && e.rotation_vector);
  if (angle && rot.empty())
    throw ShapeError("eval: rotation-angle peaks need 3 columns or columns rx, ry, rz; got " + std::to_string(e.dims) + " columns");
  e.peak_signal_is_angle = angle;
  if (angle) {
    auto index = torch::tensor(rot, torch::kInt64);
    e.ref_peak_signal = ref.index_select(1, index).norm(2, 1, true);
    e.pred_peak_signal = pred.index_select(1, index).norm(2, 1, true);
  } else {
    e.ref_peak_signal = ref;
    e.pred_peak_signal = pred;
  }
  std::vector<TwvResult> parts;
  for (int64_t s = 0; s < e.ref_peak_signal.size(1); ++s) {
    auto rp = select_peaks(find_peaks(e.ref_peak_signal.select(1, s), options.ampd), mask);
    auto pp = select_peaks(find_peaks(e.pred_peak_signal.select(1, s), options.ampd), mask);
    parts.push_back(twv(rp, pp, e.speaking_frames, options.twv));
    e.ref_peaks.push_back(std::move(rp));
    e.pred_peaks.push_back(std::move(pp));
  }
  e.twv = pool_twv(parts, options.twv);

  KinematicsOptions ko;
  ko.fps = options.fps;
  ko.bins = options.histogram_bins;
  ko.joint_dims = options.joint_dims > 0 ? options.joint_dims : (e.dims % 3 == 0 ? 3 : 1);
  e.kinematics = compare_kinematics(ref, pred, ko);
  if (options.positions) e.position_error = position_error(ref, pred, ko.joint_dims);

  if (options.fgd_extractor) {
    const auto& fx = *options.fgd_extractor;
    e.fgd_chunk = fx.chunk_length();
    e.fgd_hop = hop_for(options.fgd_hop, e.fgd_chunk);
    const auto fr = fx.features(ref, e.fgd_hop), fp = fx.features(pred, e.fgd_hop);
    check_chunks(fr, e.frames, e.fgd_chunk, e.fgd_hop, "FGD");
    e.fgd = compare_features(fr, fp);
  }
  if (options.fgd_raw) {
    e.fgd_raw_chunk = options.fgd_chunk;
    e.fgd_raw_hop = hop_for(options.fgd_hop, e.fgd_raw_chunk);
    const auto cr = motion_chunks(ref, e.fgd_raw_chunk, e.fgd_raw_hop);
    const auto cp = motion_chunks(pred, e.fgd_raw_chunk, e.fgd_raw_hop);
    check_chunks(cr, e.frames, e.fgd_raw_chunk, e.fgd_raw_hop, "raw FGD");
    e.fgd_raw = compare_features(cr, cp);
  }
  if (options.onsets) {
    auto bo = options.beat;
    bo.joint_dims = ko.joint_dims;
    e.beat_sigma = bo.sigma;
    e.beat_ref = beat_alignment(kinematic_beats(ref, options.fps, bo), *options.onsets, bo);
    e.beat_pred = beat_alignment(kinematic_beats(pred, options.fps, bo), *options.onsets, bo);
  }
  if (options.genea) {
    auto go = *options.genea;
    go.fps = options.fps;
    e.genea = genea_kinematics(ref, pred, go);
  }
  return e;
}

nlohmann::json to_json(const TwvResult& r) {
  return {{"p_miss", r.p_miss},           {"p_fa", r.p_fa},         {"twv", r.twv},
          {"beta", r.beta},               {"n_true", r.n_true},     {"n_correct", r.n_correct},
          {"n_spurious", r.n_spurious},   {"n_duplicate", r.n_duplicate},
          {"n_predicted", r.n_predicted}, {"n_nt", r.n_nt},         {"t_speech", r.t_speech}};
}

namespace {
nlohmann::json stats_json(const DerivativeStats& s) {
  return {{"mean", s.mean}, {"max", s.max}, {"per_joint", s.per_joint}};
}
nlohmann::json kin_json(const Kinematics& k) {
  return {{"velocity", stats_json(k.velocity)},
          {"acceleration", stats_json(k.acceleration)},
          {"jerk", stats_json(k.jerk)}};
}
}  // namespace

nlohmann::json Evaluation::to_json() const {
  nlohmann::json j;
  j["frames"] = frames;
  j["dims"] = dims;
  j["fps"] = fps;
  j["nmse"] = nmse.nmse;
  nlohmann::json per_dim = nlohmann::json::array();
  for (double v : nmse.per_dim) per_dim.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr));
  j["nmse_per_dim"] = per_dim;
  j["nmse_constant_dims"] = nmse.constant_dims;
  if (local_cca) {
    j["local_cca"] = local_cca->score;
    j["local_cca_windows"] = local_cca->windows;
  } else {
    j["local_cca"] = nullptr;
    j["local_cca_note"] = local_cca_note;
  }
  j["twv"] = eval::to_json(twv);
  j["peak_signal"] = peak_signal_is_angle ? "angle" : "columns";
  j["speaking_frames"] = speaking_frames;
  nlohmann::json kin;
  kin["ref"] = kin_json(kinematics.ref);
  kin["pred"] = kin_json(kinematics.pred);
  kin["hellinger_speed"] = kinematics.hellinger_speed;
  kin["hellinger_acceleration"] = kinematics.hellinger_acceleration;
  kin["hellinger_jerk"] = kinematics.hellinger_jerk;
  kin["hellinger_speed_per_joint"] = kinematics.hellinger_speed_per_joint;
  kin["joint_dims"] = kinematics.ref.velocity.magnitude.size(1) > 0 ? dims / kinematics.ref.velocity.magnitude.size(1) : 0;
  j["kinematics"] = kin;
  auto fgd_json = [](const FgdResult& r, int64_t chunk, int64_t hop) {
    return nlohmann::json{{"fgd", r.fgd},
                          {"chunk_frames", chunk},
                          {"hop", hop},
                          {"ref_chunks", r.ref_chunks},
                          {"pred_chunks", r.pred_chunks},
                          {"feature_dims", r.feature_dims},
                          {"diversity_ref", r.diversity_ref},
                          {"diversity_pred", r.diversity_pred}};
  };
  if (fgd) j["fgd"] = fgd_json(*fgd, fgd_chunk, fgd_hop);
  if (fgd_raw) j["fgd_raw"] = fgd_json(*fgd_raw, fgd_raw_chunk, fgd_raw_hop);
  if (beat_ref) {
    auto score = [](const BeatAlignment& b) { return b.score ? nlohmann::json(*b.score) : nlohmann::json(nullptr); };
    j["beat_alignment"] = {{"ref", score(*beat_ref)},
                           {"pred", score(*beat_pred)},
                           {"motion_beats_ref", beat_ref->motion_beats},
                           {"motion_beats_pred", beat_pred->motion_beats},
                           {"onsets", beat_ref->onsets},
                           {"sigma", beat_sigma}};
  }
  if (genea)
    j["genea"] = {{"acceleration_ref", genea->mean_acceleration_ref},
                  {"acceleration_pred", genea->mean_acceleration_pred},
                  {"jerk_ref", genea->mean_jerk_ref},
                  {"jerk_pred", genea->mean_jerk_pred},
                  {"acceleration_per_joint_ref", genea->acceleration_ref},
                  {"acceleration_per_joint_pred", genea->acceleration_pred},
                  {"jerk_per_joint_ref", genea->jerk_ref},
                  {"jerk_per_joint_pred", genea->jerk_pred},
                  {"speed_bin_edges", genea->edges},
                  {"speed_counts_ref", genea->speed_counts_ref},
                  {"speed_counts_pred", genea->speed_counts_pred},
                  {"speed_beyond_ref", genea->speed_beyond_ref},
                  {"speed_beyond_pred", genea->speed_beyond_pred},
                  {"hellinger_speed", genea->hellinger_speed}};
  if (position_error)
    j["position_error"] = {{"mae", position_error->mae},
                           {"mean_distance", position_error->mean_distance},
                           {"per_joint", position_error->per_joint}};
  return j;
}

torch::Tensor read_speaking_mask(const std::string& path, int64_t frames, double fps) {
  auto t = core::read_table(path);
  auto has = [&](const char* n) { return std::find(t.columns.begin(), t.columns.end(), n) != t.columns.end(); };
  auto mask = torch::zeros({frames}, torch::kBool);
  if (has("start") && has("end")) {
    const int64_t cs = t.column("start", path), ce = t.column("end", path);
    const int64_t csp = has("speaker") ? t.column("speaker", path) : -1;
    auto d = t.data.contiguous();
    for (int64_t r = 0; r < t.rows(); ++r) {
      const double s = d[r][cs].item<double>(), e = d[r][ce].item<double>();
      if (!(e >= s)) throw ParseError(path, r + 2, "turn ends (" + std::to_string(e) + ") before it starts (" + std::to_string(s) + ")");
      if (csp >= 0 && d[r][csp].item<double>() != 0) continue;
      // Frame t is speaking when start <= t/fps < end.
      const int64_t a = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(s * fps - 1e-9)));
      const int64_t b = std::min<int64_t>(frames, static_cast<int64_t>(std::ceil(e * fps - 1e-9)));
      if (b > a) mask.slice(0, a, b).fill_(true);
    }
    return mask;
  }
  if (t.data.size(1) != 1)
    throw ParseError(path, 1, "expected turns (columns start,end[,speaker]) or one 0/1 column per frame, got " +
                                  std::to_string(t.data.size(1)) + " columns");
  if (t.rows() != frames)
    throw ParseError(path, 0, "speaking mask has " + std::to_string(t.rows()) + " rows, the streams " +
                                  std::to_string(frames) + " frames");
  auto col = t.data.select(1, 0);
  auto bad = (col != 0) & (col != 1);
  if (bad.any().item<bool>()) {
    const int64_t row = bad.nonzero()[0][0].item<int64_t>();
    throw ParseError(path, row + 2, "speaking mask values must be 0 or 1");
  }
  return col != 0;
}

std::vector<std::pair<int64_t, int64_t>> mask_spans(const torch::Tensor& mask_in) {
  auto m = mask_in.to(torch::kBool).reshape({-1}).contiguous();
  const bool* p = m.data_ptr<bool>();
  std::vector<std::pair<int64_t, int64_t>> spans;
  const int64_t n = m.size(0);
  for (int64_t i = 0; i < n;) {
    if (!p[i]) { ++i; continue; }
    int64_t j = i;
    while (j < n && p[j]) ++j;
    spans.emplace_back(i, j);
    i = j;
  }
  return spans;
}

}  // namespace motion::eval
