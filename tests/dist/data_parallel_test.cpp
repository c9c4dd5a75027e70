// Data-parallel training in float64 (docs/distributed.md): 2 ranks (forked processes, Gloo on
// loopback) at batch B/2 end with the weights of one process at batch B to 1e-10 relative, for
// an FNN regressor, an LSTM regressor and the CCCAE (CCA term over the all-gathered views), and
// clearly not with those of one process at batch B/2 (the check can fail). The processes are
// forked before this process runs any LibTorch code, so no thread pool crosses a fork.
#include <catch2/catch.hpp>

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "common/scratch_dir.h"
#include "libmotion/core/config.h"
#include "libmotion/dist/process_group.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/data_parallel.h"
#include "libmotion/train/trainer.h"

using namespace motion;

namespace {

constexpr int64_t kBatch = 32;

std::shared_ptr<nn::NetworkImpl> network(const std::string& kind) {
  const char* yaml = kind == "fnn"    ? "{type: regressor, feature_dim: 6, context: 0, output_dim: 3, hidden: [16, 8]}"
                     : kind == "lstm" ? "{type: regressor, feature_dim: 6, context: 0, output_dim: 3, hidden: [lstm8, 8], sequence_length: 10}"
                                      : "{type: cccae, input_dim: 6, hidden: [8], bottleneck: 2}";
  torch::manual_seed(3);
  auto m = nn::build_network(core::ConfigNode::load_string(yaml));
  m->to(torch::kDouble);
  return m;
}

// Training and validation items of `kind`, float64, the same in every process.
std::pair<train::TensorDataset, train::TensorDataset> data(const std::string& kind) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(17);
  auto make = [&](int64_t n) {
    const bool seq = kind == "lstm";
    auto x = seq ? torch::randn({n / 10, 10, 6}, g, torch::kDouble) : torch::randn({n, 6}, g, torch::kDouble);
    auto y = torch::stack({x.select(-1, 0) - 0.5 * x.select(-1, 1), torch::tanh(x.select(-1, 2)),
                           0.3 * x.select(-1, 3) * x.select(-1, 4)}, -1);
    return train::TensorDataset(x, y + 0.05 * torch::randn(y.sizes(), g, torch::kDouble));
  };
  return {make(kind == "lstm" ? 1600 : 400), make(kind == "lstm" ? 400 : 100)};
}

// One training run; rank < 0: a single process. Returns the exit status for the child.
int run(const std::string& kind, int64_t batch, int rank, int port, const std::string& dir) {
  try {
    torch::set_num_threads(1);
    auto model = network(kind);
    auto [tr, va] = data(kind);
    if (kind != "cccae") model->set_target_variance(torch::ones({3}));
    train::TrainerOptions o;
    o.epochs = 2;
    o.batch_size = kind == "lstm" ? batch / 4 : batch;
    o.learning_rate = 2e-3;
    o.seed = 5;
    o.deterministic = true;
    o.progress = 0;
    std::filesystem::create_directories(dir);
    train::Trainer t(model, o, dir);
    if (rank >= 0) {
      dist::GroupOptions g;
      g.world_size = 2;
      g.rank = rank;
      g.master_port = port;
      g.timeout_seconds = 30;
      t.set_data_parallel(std::make_shared<train::DataParallel>(
          std::make_shared<dist::ProcessGroup>(g, "float64 test")));
    }
    t.fit(tr, &va);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s rank %d: %s\n", kind.c_str(), rank, e.what());
    return 1;
  }
}

int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(s);
  return ntohs(a.sin_port);
}

// max |a − b| / max |b| over the parameters of the two runs' model.pt.
double difference(const std::string& kind, const std::string& a, const std::string& b) {
  auto ma = network(kind), mb = network(kind);
  nn::load_weights(*ma, a + "/model.pt");
  nn::load_weights(*mb, b + "/model.pt");
  const auto pa = ma->parameters(), pb = mb->parameters();
  double worst = 0;
  for (size_t i = 0; i < pa.size(); ++i) {
    REQUIRE(pa[i].scalar_type() == torch::kDouble);
    const double scale = std::max(pb[i].abs().max().item<double>(), 1e-300);
    worst = std::max(worst, (pa[i] - pb[i]).abs().max().item<double>() / scale);
  }
  return worst;
}

}  // namespace

TEST_CASE("2 ranks at batch B/2 train the weights of 1 process at batch B (float64)", "[dist]") {
  motion::testing::ScratchDir scratch("dist_float64");
  const std::vector<std::string> kinds{"fnn", "lstm", "cccae"};
  // Every run forked first (per network: one process at B, one at B/2, two ranks at B/2).
  for (const auto& kind : kinds) {
    const int port = free_port();
    std::vector<pid_t> kids;
    const auto dir = [&](const std::string& s) { return scratch.str(kind + "_" + s); };
    struct Job { int64_t batch; int rank; std::string out; };
    for (const Job& j : {Job{kBatch, -1, dir("one")}, Job{kBatch / 2, -1, dir("half")},
                         Job{kBatch / 2, 0, dir("two")}, Job{kBatch / 2, 1, dir("two_rank1")}}) {
      const pid_t pid = ::fork();
      REQUIRE(pid >= 0);
      if (pid == 0) ::_exit(run(kind, j.batch, j.rank, port, j.out));
      kids.push_back(pid);
    }
    // Every child is reaped (killed after 120 s) before anything is checked, so that none
    // outlives the scratch folder.
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    std::vector<int> statuses;
    bool late = false;
    for (pid_t pid : kids) {
      int status = 0;
      while (::waitpid(pid, &status, WNOHANG) == 0) {
        if (!late && std::chrono::steady_clock::now() > until) {
          late = true;
          for (pid_t k : kids) ::kill(k, SIGKILL);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      statuses.push_back(status);
    }
    INFO(kind);
    REQUIRE_FALSE(late);
    for (int status : statuses) {
      REQUIRE(WIFEXITED(status));
      REQUIRE(WEXITSTATUS(status) == 0);
    }
  }
  for (const auto& kind : kinds) {
    const auto dir = [&](const std::string& s) { return scratch.str(kind + "_" + s); };
    const double same = difference(kind, dir("two"), dir("one"));
    const double other = difference(kind, dir("half"), dir("one"));
    WARN(kind << ": largest relative difference, 2 ranks x B/2 vs 1 x B " << same
              << ", 1 x B/2 vs 1 x B " << other);
    CHECK(same <= 1e-10);
    CHECK(other > 1e-4);
    CHECK_FALSE(std::filesystem::exists(dir("two_rank1") + "/model.pt"));  // rank 0 alone writes
  }
}
