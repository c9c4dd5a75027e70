// `motion export`: one TorchScript file (with meta.json) from a pipeline description or from a
// run directory of trained networks.
#include <torch/torch.h>

#include "command.h"
#include "libmotion/core/error.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/spec_io.h"

namespace {

struct Opts {
  std::string pipeline, run, out;
};

int run(const Opts& o) {
  namespace ex = motion::exporting;
  if (o.pipeline.empty() == o.run.empty()) throw motion::UsageError("give exactly one of --pipeline and --run");
  if (!o.run.empty()) {
    // A run directory with export.yaml, the networks' weights and the normalisers.
    nlohmann::json j = ex::export_run(o.run, o.out);
    j["run_dir"] = o.run;
    motion::app::print_json(j);
    return 0;
  }
  const ex::PipelineSpec spec = ex::read_pipeline_file(o.pipeline);
  ex::export_model(spec, o.out);
  nlohmann::json j = ex::make_meta(spec);
  j.erase("info");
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
                             return [o] { return run(*o); };
                           });

}  // namespace
