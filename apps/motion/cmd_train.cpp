// `motion train --config CFG.yaml --out RUN_DIR [--set key=value ...] [--resume]`: trains any
// network of models/*.yaml (embedding, regressor, post-filter) on aligned feature and motion
// files (libmotion/train/train_from_config.h describes the configuration and the run folder).
// Exit status 130 after SIGINT/SIGTERM (a checkpoint is saved; continue with --resume).
// --stop-at-step N stops the process (SIGSTOP) right after optimiser step N, before that
// step's checkpoint, so that a test or a debugger acts at a known point; SIGCONT continues.
#include <spdlog/spdlog.h>

#include <csignal>

#include "command.h"
#include "libmotion/train/train_from_config.h"

namespace {

struct Opts {
  motion::train::RunOptions run;
  bool progress = false;
  bool no_progress = false;
  int64_t stop_at_step = 0;
};

motion::app::Registrar reg(
    "train", "Train a network from a YAML configuration into a run folder",
    [](CLI::App& sub) -> motion::app::Runner {
      auto o = std::make_shared<Opts>();
      sub.add_option("--config", o->run.config, "Training configuration (YAML)")
          ->required()
          ->check(CLI::ExistingFile);
      sub.add_option("--out", o->run.out, "Run folder (created if absent)")->required();
      sub.add_option("--set", o->run.overrides,
                     "Override a configuration value, e.g. --set train.epochs=5 "
                     "--set model.bottleneck=60");
      sub.add_flag("--resume", o->run.resume, "Continue the run in --out from its checkpoint");
      sub.add_flag("--progress", o->progress, "Always show the progress bar");
      sub.add_flag("--no-progress", o->no_progress, "Never show the progress bar");
      sub.add_option("--stop-at-step", o->stop_at_step,
                     "Stop the process (SIGSTOP) after optimiser step N; SIGCONT continues")
          ->check(CLI::PositiveNumber);
      return [o] {
        if (o->progress) o->run.progress = 1;
        if (o->no_progress) o->run.progress = 0;
        if (o->stop_at_step > 0)
          o->run.step_hook = [n = o->stop_at_step](int64_t step) {
            if (step == n) std::raise(SIGSTOP);
            return true;
          };
        auto r = motion::train::run_training(o->run);
        motion::app::print_json(r.metrics);
        if (r.metrics["interrupted"].get<bool>()) {
          spdlog::warn("train: interrupted after step {}; checkpoint saved in {} "
                       "(continue with --resume)",
                       r.fit.steps, o->run.out);
          return 130;
        }
        return 0;
      };
    });

}  // namespace
