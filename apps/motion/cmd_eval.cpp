// `motion eval --ref REF --pred PRED [--fps F] [--speaking MASK.csv] [--trim] [--out DIR]`
// (CSV, NPY or BVH inputs):
// every metric of docs/metrics.md for one predicted stream against its reference, printed as JSON;
// with --out also a report (results.json, results.md, SVG figures) in DIR.
#include <torch/torch.h>

#include <cmath>
#include <sstream>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/streams.h"
#include "libmotion/motion/bvh.h"

namespace {

struct Options {
  std::string ref, pred, speaking, out, peaks = "auto", joints;
  double fps = 0;
  bool trim = false, positions = false, bvh_rotations = false;
  int64_t window = 300, hop = 150, bins = 50, joint_dims = 0;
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
        torch::Tensor mask;
        if (!o->speaking.empty()) mask = motion::eval::read_speaking_mask(o->speaking, ref.data.size(0), eo.fps);
        auto e = motion::eval::evaluate(ref.data, pred.data, ref.columns, mask, eo);
        auto j = e.to_json();
        j["ref"] = o->ref;
        j["pred"] = o->pred;
        j["fps_source"] = fps_source;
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
