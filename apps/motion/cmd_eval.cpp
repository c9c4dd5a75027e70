// `motion eval --ref REF --pred PRED [--fps F] [--speaking MASK.csv] [--trim] [--out DIR]`
// (CSV, NPY or BVH inputs):
// every metric of docs/metrics.md for one predicted stream against its reference, printed as JSON;
// with --out also a report (results.json, results.md, SVG figures) in DIR. Optionally FGD
// (--fgd-model, --fgd-raw), beat alignment (--audio) and GENEA's kinematics (--genea).
#include <torch/torch.h>

#include <cmath>
#include <sstream>

#include "command.h"
#include "libmotion/audio/io.h"
#include "libmotion/audio/onsets.h"
#include "libmotion/core/error.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/streams.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/train/chunk_encoder_run.h"

namespace {

struct Options {
  std::string ref, pred, speaking, out, peaks = "auto", joints;
  double fps = 0;
  bool trim = false, positions = false, bvh_rotations = false;
  int64_t window = 300, hop = 150, bins = 50, joint_dims = 0;
  // Beyond the thesis (docs/metrics.md).
  std::string fgd_model, audio, beat_direction = "motion";
  bool fgd_raw = false, genea = false;
  int64_t fgd_chunk = 30, fgd_hop = 0;
  double beat_sigma = 0.1, beat_smooth = 0, genea_bin_width = 0.05, genea_range = 1.0;
};

motion::app::Registrar reg(
    "eval", "Evaluate predicted motion against the reference (NMSE, local CCA, TWV, kinematics) as JSON",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Options>();
      sub.add_option("--ref", o->ref, "Reference motion: .csv with a header, .npy (frames as rows) or .bvh")->required();
      sub.add_option("--pred", o->pred, "Predicted motion, same layout")->required();
      sub.add_option("--fps", o->fps, "Frames per second (default: from a 'time' column, else 100)");
      sub.add_option("--speaking", o->speaking,
                     "Speaking turns (start,end[,speaker] in s) or a per-frame 0/1 column: peaks count on speech only");
      sub.add_flag("--trim", o->trim, "Cut both streams to the shorter instead of failing on unequal lengths");
      sub.add_flag("--positions", o->positions, "Streams are joint positions (x,y,z per joint): report position error");
      sub.add_option("--peaks", o->peaks, "Peak signal: auto (angle for rotation vectors), angle, columns")
          ->check(CLI::IsMember({"auto", "angle", "columns"}));
      sub.add_option("--joint-dims", o->joint_dims, "Columns per joint for kinematics (default 3 if D%3==0, else 1)");
      sub.add_option("--cca-window", o->window, "Local CCA window, frames");
      sub.add_option("--cca-hop", o->hop, "Local CCA hop, frames");
      sub.add_option("--bins", o->bins, "Kinematic histogram bins");
      sub.add_option("--joints", o->joints,
                     "BVH input: comma-separated joints, or 'upper-body' (GENEA's 15); default all");
      sub.add_flag("--bvh-rotations", o->bvh_rotations, "BVH input: local rotation vectors instead of global positions");
      sub.add_option("--out", o->out, "Run directory for results.json, results.md and figures");
      sub.add_option("--fgd-model", o->fgd_model,
                     "FGD in a learned space: a `motion train` run of models/fgd_ae.yaml (chunk autoencoder)");
      sub.add_flag("--fgd-raw", o->fgd_raw, "FGD and diversity on raw flattened chunks");
      sub.add_option("--fgd-chunk", o->fgd_chunk, "Frames per raw FGD chunk (GENEA: 30, 60, 90)");
      sub.add_option("--fgd-hop", o->fgd_hop, "Frames between FGD chunks (default: half a chunk)");
      sub.add_option("--audio", o->audio, "Speech of the take (WAV): beat alignment of onsets and kinematic beats");
      sub.add_option("--beat-sigma", o->beat_sigma, "Beat alignment tolerance sigma, seconds");
      sub.add_option("--beat-smooth", o->beat_smooth, "Gaussian smoothing of the joint speed before its minima, seconds");
      sub.add_option("--beat-direction", o->beat_direction,
                     "Average over kinematic beats ('motion', Li et al. 2021) or over onsets ('onset')")
          ->check(CLI::IsMember({"motion", "onset"}));
      sub.add_flag("--genea", o->genea, "Also GENEA 2020's kinematic conventions (positions in their units)");
      sub.add_option("--genea-bin-width", o->genea_bin_width, "GENEA speed histogram bin width, units per frame");
      sub.add_option("--genea-range", o->genea_range, "GENEA speed histogram range, units per frame");
      return [o] {
        motion::eval::StreamReadOptions ro;
        ro.bvh_rotations = o->bvh_rotations;
        if (o->joints == "upper-body") {
          ro.joints = motion::motion::genea_upper_body_joints();
        } else {
          std::stringstream ss(o->joints);
          for (std::string name; std::getline(ss, name, ',');)
            if (!name.empty()) ro.joints.push_back(name);
        }
        auto ref = motion::eval::read_motion_stream(o->ref, ro);
        auto pred = motion::eval::read_motion_stream(o->pred, ro);
        motion::eval::align_streams(ref, pred, o->trim);
        motion::eval::EvalOptions eo;
        std::string fps_source = "--fps";
        if (o->fps > 0) {
          eo.fps = o->fps;
        } else if (o->fps < 0 || std::isnan(o->fps)) {
          throw motion::UsageError("--fps must be > 0");
        } else if (ref.fps > 0) {
          eo.fps = ref.fps;
          fps_source = "time column of " + o->ref;
        } else {
          eo.fps = 100;
          fps_source = "default";
        }
        eo.local_cca.window = o->window;
        eo.local_cca.hop = o->hop;
        eo.histogram_bins = o->bins;
        eo.joint_dims = o->joint_dims;
        eo.positions = o->positions || (ref.positions && pred.positions);
        eo.peaks = o->peaks == "angle"     ? motion::eval::PeakSignal::kAngle
                   : o->peaks == "columns" ? motion::eval::PeakSignal::kColumns
                                           : motion::eval::PeakSignal::kAuto;
        if (!o->fgd_model.empty()) {
          auto run = motion::train::load_chunk_encoder(o->fgd_model);
          eo.fgd_extractor = std::make_shared<const motion::eval::FgdExtractor>(std::move(run.encoder), std::move(run.motion_norm));
        }
        eo.fgd_raw = o->fgd_raw;
        eo.fgd_chunk = o->fgd_chunk;
        eo.fgd_hop = o->fgd_hop;
        eo.beat.sigma = o->beat_sigma;
        eo.beat.smooth_seconds = o->beat_smooth;
        eo.beat.direction = o->beat_direction == "onset" ? motion::eval::BeatDirection::kPerOnset
                                                         : motion::eval::BeatDirection::kPerMotionBeat;
        if (!o->audio.empty()) {
          const auto a = motion::audio::read_audio(o->audio);
          eo.onsets = motion::audio::spectral_flux_onsets(motion::audio::mix_down(a), a.sample_rate).times;
        }
        if (o->genea) {
          motion::eval::GeneaKinematicsOptions go;
          go.bin_width = o->genea_bin_width;
          go.range = o->genea_range;
          go.joint_dims = o->joint_dims > 0 ? o->joint_dims : 3;
          eo.genea = go;
        }
        torch::Tensor mask;
        if (!o->speaking.empty()) mask = motion::eval::read_speaking_mask(o->speaking, ref.data.size(0), eo.fps);
        auto e = motion::eval::evaluate(ref.data, pred.data, ref.columns, mask, eo);
        auto j = e.to_json();
        j["ref"] = o->ref;
        j["pred"] = o->pred;
        j["fps_source"] = fps_source;
        if (!o->audio.empty()) j["audio"] = o->audio;
        if (!o->out.empty()) {
          motion::eval::Report report("Evaluation of " + o->pred + " against " + o->ref);
          motion::eval::add_evaluation(report, e, ref.data, pred.data, mask, ref.columns);
          report.results() = j;
          report.write(o->out);
        }
        motion::app::print_json(j);
        return 0;
      };
    });

}  // namespace
