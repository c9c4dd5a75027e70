// `motion train --config CFG.yaml --out RUN_DIR [--set key=value ...] [--resume]`: trains any
// network of models/*.yaml (embedding, regressor, post-filter) on aligned feature and motion
// files (libmotion/train/train_from_config.h describes the configuration and the run folder).
// Exit status 130 after SIGINT/SIGTERM (a checkpoint is saved; continue with --resume).
// --stop-at-step N stops the process (SIGSTOP) right after optimiser step N, before that
// step's checkpoint, so that a test or a debugger acts at a known point; SIGCONT continues.
// Data-parallel (docs/distributed.md): `--world-size N --rank R --master host:port` on each of N
// processes, or torchrun's environment (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT) when the
// flags are absent: `torchrun --no_python --nproc_per_node 2 -r 2 -t 2 motion train ...`.
#include <spdlog/spdlog.h>

#include <csignal>
#include <cstdlib>

#include "command.h"
#include "libmotion/train/train_from_config.h"

namespace {

struct Opts {
  motion::train::RunOptions run;
  bool progress = false;
  bool no_progress = false;
  int64_t stop_at_step = 0;
  int world_size = 0;
  int rank = 0;
  std::string master;
  double timeout = 60;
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
      sub.add_option("--world-size", o->world_size,
                     "Processes of a data-parallel run (default: WORLD_SIZE, else 1)")
          ->check(CLI::PositiveNumber);
      sub.add_option("--rank", o->rank, "This process's rank, 0..world-size-1 (with --world-size)")
          ->check(CLI::NonNegativeNumber);
      sub.add_option("--master", o->master,
                     "host:port of rank 0's rendezvous store (with --world-size; default "
                     "127.0.0.1:29500)");
      sub.add_option("--dist-timeout", o->timeout,
                     "Seconds a rank waits at rendezvous or for a peer in a collective before it "
                     "stops with an error")
          ->check(CLI::PositiveNumber);
      return [o, &sub] {
        if (o->world_size > 0) {
          o->run.dist = {};
          o->run.dist.world_size = o->world_size;
          o->run.dist.rank = o->rank;
          if (!o->master.empty()) o->run.dist.set_master(o->master);
        } else {
          if (o->rank != 0 || !o->master.empty())
            throw motion::UsageError("--rank and --master need --world-size");
          o->run.dist = motion::dist::GroupOptions::from_env();
        }
        o->run.dist.timeout_seconds = o->timeout;
        o->run.dist.validate();
        // No thread count given, one process: the network's measured default (core/threads.h).
        // The ranks of a data-parallel run share the cores and keep one intra-op thread each.
        o->run.network_threads = sub.get_parent()->count("--threads") == 0 &&
                                 std::getenv("MOTION_INTRA_OP_THREADS") == nullptr && o->run.dist.world_size <= 1;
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
