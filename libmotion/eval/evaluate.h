#pragma once
// Evaluation of a predicted motion stream against its reference: the metrics of docs/metrics.md in
// one call (what `motion eval` prints and what the recipes put into their reports).
//
// Peaks for TWV are taken on
//   * the rotation angle ‖r‖ per frame when the stream is a rotation vector (3 columns, or
//     columns named rx, ry, rz among others: the thesis's head motion);
//   * otherwise every column separately, with the counts pooled over columns:
//     P_miss = 1 − ΣN_correct/ΣN_true, P_FA = ΣN_spurious/ΣN_NT (N_NT per column as in twv.h).
// With a speaking mask only the peaks on speaking frames count and T_speech is the number of
// speaking frames (docs/metrics.md); without one every frame counts.
#include <nlohmann/json.hpp>
#include <torch/types.h>

#include <memory>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "libmotion/eval/beat.h"
#include "libmotion/eval/cca.h"
#include "libmotion/eval/fgd.h"
#include "libmotion/eval/kinematics.h"
#include "libmotion/eval/metrics.h"
#include "libmotion/eval/peaks.h"
#include "libmotion/eval/twv.h"

namespace motion::eval {

enum class PeakSignal { kAuto, kAngle, kColumns };

struct EvalOptions {
  double fps = 100;                        // frames per second of both streams
  LocalCcaOptions local_cca;               // window 300, hop 150
  TwvOptions twv;                          // thesis constants
  AmpdOptions ampd;
  PeakSignal peaks = PeakSignal::kAuto;    // kAuto: angle for rotation vectors, else columns
  int64_t joint_dims = 0;                  // columns per joint for kinematics; 0 = 3 if D % 3 == 0 else 1
  bool positions = false;                  // streams are joint positions: also report MAE
  int64_t histogram_bins = 50;
  // Beyond the thesis (docs/metrics.md): FGD in a learned space (when an extractor is given;
  // chunks of its window) and on raw chunks of `fgd_chunk` frames (fgd_raw), with diversity in
  // each space; beat alignment against audio onsets (seconds) when given; GENEA 2020's
  // kinematic conventions when set (their fps is this fps).
  std::shared_ptr<const FgdExtractor> fgd_extractor;
  bool fgd_raw = false;
  int64_t fgd_chunk = 30;   // frames per raw chunk (GENEA: 30, 60 or 90)
  int64_t fgd_hop = 0;      // frames between chunks; 0 = half a chunk (ours)
  std::optional<std::vector<double>> onsets;
  BeatOptions beat;         // joint_dims follows the kinematics' joint_dims
  std::optional<GeneaKinematicsOptions> genea;
  void validate() const;
};

struct Evaluation {
  int64_t frames = 0, dims = 0;
  double fps = 0;
  bool rotation_vector = false;    // the columns hold a rotation vector
  bool peak_signal_is_angle = false;  // peaks were taken on ‖r‖
  NmseResult nmse;
  std::optional<LocalCcaResult> local_cca;  // empty when frames < window (reason in note)
  std::string local_cca_note;
  TwvResult twv;                            // pooled over peak signals
  std::vector<std::vector<int64_t>> ref_peaks, pred_peaks;  // per peak signal, counted ones
  torch::Tensor ref_peak_signal, pred_peak_signal;            // [T, S] the signals peaks are taken on
  KinematicsComparison kinematics;
  std::optional<PositionErrorResult> position_error;
  int64_t speaking_frames = 0;
  std::optional<FgdResult> fgd, fgd_raw;
  int64_t fgd_chunk = 0, fgd_raw_chunk = 0, fgd_hop = 0, fgd_raw_hop = 0;
  std::optional<BeatAlignment> beat_ref, beat_pred;
  double beat_sigma = 0;
  std::optional<GeneaKinematics> genea;

  nlohmann::json to_json() const;  // nmse, local_cca, twv{...}, kinematics{...}, ...
};

// The columns holding a rotation vector: those named rx, ry, rz if all three are present
// (in that order of the result), else 0, 1, 2 when there are exactly 3 columns, else empty.
std::vector<int64_t> rotation_columns(const std::vector<std::string>& columns, int64_t dims);

// ref and pred [T, D] (same shape, ShapeError naming both otherwise); speaking: empty or [T]
// bool. columns: names of the D columns (may be empty).
Evaluation evaluate(const torch::Tensor& ref, const torch::Tensor& pred,
                    const std::vector<std::string>& columns = {},
                    const torch::Tensor& speaking = {}, const EvalOptions& options = {});

// Pools TWV counts of several peak signals (see above). Empty input: ShapeError.
TwvResult pool_twv(const std::vector<TwvResult>& parts, const TwvOptions& options = {});

// Speaking mask for T frames from a file: either a turns table with columns start, end
// (seconds) and optionally speaker (0 = target speaks; other speakers' turns are ignored),
// frame t speaking when start ≤ t/fps < end; or a one-column per-frame 0/1 table of exactly T
// rows. ParseError naming the file otherwise.
torch::Tensor read_speaking_mask(const std::string& path, int64_t frames, double fps);

// Contiguous true runs of a mask as [start, end) frame pairs.
std::vector<std::pair<int64_t, int64_t>> mask_spans(const torch::Tensor& mask);

// JSON of a TWV result: p_miss, p_fa, twv, beta, n_true, n_correct, n_spurious, n_duplicate,
// n_predicted, n_nt, t_speech.
nlohmann::json to_json(const TwvResult& r);

}  // namespace motion::eval
