// The `motion` executable: one subcommand per capability of libmotion.
// Exit status: 0 success, 2 bad usage, 1 bad input or runtime failure.
#include <algorithm>
#include <iostream>
#include <map>

#include "command.h"
#include "libmotion/cpu/malloc_tuning.h"
#include "libmotion/core/error.h"
#include "libmotion/core/exit_status.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/threads.h"
#include "libmotion/core/version.h"

int main(int argc, char** argv) {
  CLI::App app{"libmotion " MOTION_VERSION
               ": head motion and upper-body gesture from the speech waveform"};
  app.set_version_flag("--version", std::string("libmotion ") + MOTION_VERSION);
  app.require_subcommand(1);
  bool verbose = false, quiet = false;
  int intra = 0, inter = 0;
  app.add_flag("-v,--verbose", verbose, "Debug logging");
  app.add_flag("-q,--quiet", quiet, "Errors only");
  app.add_option("--threads", intra, "Intra-op threads (default 1, or MOTION_INTRA_OP_THREADS)");
  app.add_option("--interop-threads", inter, "Inter-op threads (default 1)");

  auto& commands = motion::app::registry();
  std::sort(commands.begin(), commands.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  std::map<CLI::App*, motion::app::Runner> runners;
  for (auto& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    runners[sub] = c.setup(*sub);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "motion: " << e.what() << " (see motion --help)" << std::endl;
    return 2;
  }

  motion::core::init_logging(quiet ? motion::core::Verbosity::kQuiet
                                   : verbose ? motion::core::Verbosity::kVerbose
                                             : motion::core::Verbosity::kNormal);
  try {
    // glibc keeps LibTorch's large tensors in the heap (cpu/malloc_tuning.h).
    motion::cpu::tune_malloc();
    auto threads = motion::core::ThreadConfig::from_env();
    if (intra > 0) threads.intra_op = intra;
    if (inter > 0) threads.inter_op = inter;
    threads.apply();
    for (auto* sub : app.get_subcommands()) return runners.at(sub)();
    return 2;
  } catch (...) {
    return motion::core::report_current_exception();
  }
}
