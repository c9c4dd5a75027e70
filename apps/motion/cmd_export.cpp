// `motion export`: one TorchScript file (with meta.json) from a pipeline description or from a
// run directory of trained networks.
#include <torch/torch.h>

#include <optional>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/skeleton.h"
#include "libmotion/export/spec_io.h"
#include "libmotion/export/synthesis.h"

namespace {

struct Opts {
  std::string pipeline, run, out, quantize, calibration, skeleton;
  std::vector<std::string> int8_stages{"regressor"};
  int calibration_channel = -1;
  double range_quantile = 0.001;
};

// --quantize int8: the stages and the calibration audio at the pipeline's rate.
motion::exporting::Int8Options int8_options(const Opts& o, double sample_rate) {
  motion::exporting::Int8Options q;
  q.stages = o.int8_stages;
  q.range_quantile = o.range_quantile;
  q.calibration = motion::exporting::load_audio_for_model(o.calibration, sample_rate, o.calibration_channel).samples;
  return q;
}

int run(const Opts& o) {
  namespace ex = motion::exporting;
  if (o.pipeline.empty() == o.run.empty()) throw motion::UsageError("give exactly one of --pipeline and --run");
  if (!o.quantize.empty() && o.quantize != "int8")
    throw motion::UsageError("--quantize: unknown scheme '" + o.quantize + "' (int8 is the only one)");
  if (o.quantize.empty() && !o.calibration.empty()) throw motion::UsageError("--calibration needs --quantize int8");
  if (!o.quantize.empty() && o.calibration.empty())
    throw motion::UsageError("--quantize int8 needs --calibration AUDIO (speech that fixes the int8 input ranges)");
  if (!o.run.empty()) {
    // A run directory with export.yaml, the networks' weights and the normalisers.
    std::optional<ex::Int8Options> q;
    if (!o.quantize.empty()) q = int8_options(o, ex::run_pipeline(o.run).sample_rate);
    nlohmann::json j = ex::export_run(o.run, o.out, q ? &*q : nullptr, o.skeleton);
    j["run_dir"] = o.run;
    motion::app::print_json(j);
    return 0;
  }
  ex::PipelineSpec spec = ex::read_pipeline_file(o.pipeline);
  if (!o.skeleton.empty())
    spec.skeleton = ex::skeleton_text(motion::motion::read_bvh(o.skeleton), spec.channels, spec.fps, o.skeleton);
  if (!o.quantize.empty()) spec = ex::quantize_int8(spec, int8_options(o, spec.sample_rate));
  ex::export_model(spec, o.out);
  nlohmann::json j = ex::make_meta(spec);
  j.erase("info");
  if (j.contains("skeleton")) j["skeleton"] = true;  // recorded; the text is in the file
  j["out"] = o.out;
  motion::app::print_json(j);
  return 0;
}

motion::app::Registrar reg("export", "Export a trained pipeline as one TorchScript file with meta.json",
                           [](CLI::App& sub) -> motion::app::Runner {
                             auto o = std::make_shared<Opts>();
                             sub.add_option("--pipeline", o->pipeline, "Pipeline YAML with NPY tensors (docs/export.md)");
                             sub.add_option("--run", o->run, "Run directory with export.yaml, the trained networks and normalisers (docs/export.md)");
                             sub.add_option("--out", o->out, "Output model file (.pt)")->required();
                             sub.add_option("--skeleton", o->skeleton, "BVH whose hierarchy a body model's <joint>_rx/_ry/_rz channels drive, recorded in the file (docs/export.md)");
                             sub.add_option("--quantize", o->quantize, "int8: the regressor's dense layers in int8 (docs/export.md)");
                             sub.add_option("--calibration", o->calibration, "Speech audio fixing the int8 input ranges (with --quantize)");
                             sub.add_option("--calibration-channel", o->calibration_channel, "Channel of the calibration audio (default: mix-down)");
                             sub.add_option("--int8-stages", o->int8_stages, "Stages to quantize by name (default: regressor)")->delimiter(',');
                             sub.add_option("--int8-range-quantile", o->range_quantile,
                                            "Calibrated input ranges from the Q and 1-Q quantiles (default 0.001; 0: minimum and maximum)");
                             return [o] { return run(*o); };
                           });

}  // namespace
