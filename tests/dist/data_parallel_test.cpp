// Data-parallel training (docs/distributed.md), ranks as forked processes with Gloo on loopback.
// - Randomness: the noise a network draws during training (dropout, the post-filter's input
//   noise: the global torch generator) is a stream per rank; one process and rank 0 draw the
//   stream of torch::manual_seed(seed), as before there were ranks; a resumed 2-rank run
//   continues every rank's own stream.
// - Float64 equality: 2 ranks at batch B/2 end with the weights of one process at batch B to
//   1e-10 relative, for an FNN regressor, an LSTM regressor, the CCCAE (CCA term over the
//   all-gathered views), the double DCCCAE (its CCA terms likewise), the frame-to-sequence
//   network and the post-filter autoencoder, and clearly not with those of one process at batch
//   B/2 (the check can fail).
// - train_or_reuse on 2 ranks (the recipes' trainings): both ranks end with rank 0's weights,
//   a finished training is sent by rank 0 (rank 1 keeps no training state), and a rank whose
//   data differ is refused on both, by name.
// The processes are forked before this process runs any LibTorch code (the first test reads
// the children's draws as plain bytes), so no thread pool crosses a fork.
#include <catch2/catch.hpp>

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <thread>

#include "common/scratch_dir.h"
#include "libmotion/core/config.h"
#include "libmotion/dist/process_group.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/data_parallel.h"
#include "libmotion/train/train_or_reuse.h"
#include "libmotion/train/trainer.h"

using namespace motion;

namespace {

constexpr int64_t kBatch = 32;

// Rank `rank` of a group of 2 on loopback at `port`.
std::shared_ptr<train::DataParallel> rank_of_two(int rank, int port, const std::string& fingerprint) {
  dist::GroupOptions g;
  g.world_size = 2;
  g.rank = rank;
  g.master_port = port;
  g.timeout_seconds = 30;
  return std::make_shared<train::DataParallel>(std::make_shared<dist::ProcessGroup>(g, fingerprint));
}

// The networks: name, YAML, input and target values per item (the post-filter's target is its
// input), and whether the loss is normalised by the target variance.
struct Net {
  const char* kind;
  const char* yaml;
  int64_t in, out;
  bool variance;
};
const std::vector<Net>& networks() {
  static const std::vector<Net> all{
      {"fnn", "{type: regressor, feature_dim: 6, context: 0, output_dim: 3, hidden: [16, 8]}", 6, 3, true},
      {"lstm", "{type: regressor, feature_dim: 6, context: 0, output_dim: 3, hidden: [lstm8, 8], sequence_length: 10}", 6, 3, true},
      {"cccae", "{type: cccae, input_dim: 6, hidden: [8], bottleneck: 2}", 6, 3, false},
      // Thesis eq. 5.6: both CCA terms over the gathered views, the summed reconstructions summed.
      {"double_dcccae", "{type: double_dcccae, wave_frame_dim: 2, wave_context: 1, wave_hidden: [8], "
                        "wave_embedding: 3, motion_dim: 2, motion_frames: 3, motion_hidden: [8], motion_embedding: 2}",
       6, 6, false},
      {"frame_to_sequence", "{type: frame_to_sequence, wave_embedding: 6, hidden: [8], motion_embedding: 3, "
                            "decoder_hidden: [8], motion_dim: 2, motion_frames: 3}",
       6, 6, true},
      {"postfilter", "{type: postfilter, window: 4, hop: 2, dim: 2, hidden: [8], bottleneck: 3}", 8, 8, true},
  };
  return all;
}
const Net& net(const std::string& kind) {
  for (const auto& n : networks())
    if (kind == n.kind) return n;
  throw std::runtime_error("no network " + kind);
}

std::shared_ptr<nn::NetworkImpl> network(const std::string& kind) {
  const char* yaml = net(kind).yaml;
  torch::manual_seed(3);
  auto m = nn::build_network(core::ConfigNode::load_string(yaml));
  m->to(torch::kDouble);
  return m;
}

// Training and validation items of `kind`, float64, the same in every process.
std::pair<train::TensorDataset, train::TensorDataset> data(const std::string& kind) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(17);
  const auto& k = net(kind);
  const auto mix = torch::randn({k.in, k.out}, g, torch::kDouble);
  auto make = [&](int64_t n) {
    const bool seq = kind == "lstm";
    auto x = seq ? torch::randn({n / 10, 10, k.in}, g, torch::kDouble) : torch::randn({n, k.in}, g, torch::kDouble);
    if (kind == "postfilter") return train::TensorDataset(x, x);
    auto y = k.out == 3 ? torch::stack({x.select(-1, 0) - 0.5 * x.select(-1, 1), torch::tanh(x.select(-1, 2)),
                                        0.3 * x.select(-1, 3) * x.select(-1, 4)}, -1)
                        : torch::tanh(x.matmul(mix));
    return train::TensorDataset(x, y + 0.05 * torch::randn(y.sizes(), g, torch::kDouble));
  };
  return {make(kind == "lstm" ? 1600 : 400), make(kind == "lstm" ? 400 : 100)};
}

// One training run; rank < 0: a single process. Rank 1 saves the weights it ends with as
// final.pt. `min_delta` > 0 makes epoch 1 the best one (restored at the end: rank 0 alone keeps
// best.pt, and sends it). Returns the exit status for the child.
int run(const std::string& kind, int64_t batch, int rank, int port, const std::string& dir,
        double min_delta = 0) {
  try {
    torch::set_num_threads(1);
    auto model = network(kind);
    auto [tr, va] = data(kind);
    if (net(kind).variance) model->set_target_variance(torch::ones({net(kind).out}, torch::kDouble));
    train::TrainerOptions o;
    o.epochs = 2;
    o.batch_size = kind == "lstm" ? batch / 4 : batch;
    o.learning_rate = 2e-3;
    o.seed = 5;
    o.deterministic = true;
    o.progress = 0;
    o.min_delta = min_delta;
    std::filesystem::create_directories(dir);
    train::Trainer t(model, o, dir);
    if (rank >= 0) t.set_data_parallel(rank_of_two(rank, port, "float64 test"));
    t.fit(tr, &va);
    if (rank == 1) nn::save_weights(*model, dir + "/final.pt");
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

// Waits for every child (killed after `seconds`); true when all exited with status 0 (each
// child's exit status, -1 when killed, in `statuses`). Every child is reaped before anything is
// checked, so that none outlives the scratch folder.
bool reap(const std::vector<pid_t>& kids, int seconds, std::vector<int>* statuses = nullptr) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  bool late = false, ok = true;
  for (pid_t pid : kids) {
    int status = 0;
    while (::waitpid(pid, &status, WNOHANG) == 0) {
      if (!late && std::chrono::steady_clock::now() > until) {
        late = true;
        for (pid_t k : kids) ::kill(k, SIGKILL);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ok = ok && WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (statuses != nullptr) statuses->push_back(WIFEXITED(status) ? WEXITSTATUS(status) : -1);
  }
  return ok && !late;
}

// ---------------------------------------------------------------------------- noise

constexpr uint64_t kNoiseSeed = 11;
constexpr int64_t kNoiseItems = 400, kNoiseDim = 4;

// A linear map trained on noisy inputs; the noise is drawn as the post-filter draws its input
// noise (torch::randn_like from the global generator) and recorded.
class NoiseProbeImpl : public nn::NetworkImpl {
 public:
  explicit NoiseProbeImpl(std::vector<torch::Tensor>* drawn) : drawn_(drawn) {
    lin_ = register_module("lin", torch::nn::Linear(kNoiseDim, 2));
    to(torch::kDouble);
  }
  std::string kind() const override { return "noise_probe"; }
  nn::DataLayout layout() const override { return {}; }
  nn::LossTerms loss(const torch::Tensor& x, const torch::Tensor& y) override {
    auto in = x;
    if (is_training()) {
      auto e = torch::randn_like(x);
      drawn_->push_back(e.detach().clone());
      in = x + 0.1 * e;
    }
    nn::LossTerms l;
    l.total = (lin_->forward(in) - y).pow(2).mean();
    return l;
  }
  torch::Tensor predict(const torch::Tensor& x) override { return lin_->forward(x); }

 private:
  torch::nn::Linear lin_{nullptr};
  std::vector<torch::Tensor>* drawn_;
};

void write_draws(const std::vector<torch::Tensor>& draws, const std::string& file) {
  auto all = torch::cat(draws).contiguous();
  std::ofstream out(file, std::ios::binary);
  out.write(static_cast<const char*>(all.data_ptr()), static_cast<std::streamsize>(all.nbytes()));
}

std::vector<double> read_draws(const std::string& file) {
  std::ifstream in(file, std::ios::binary | std::ios::ate);
  std::vector<double> v(static_cast<size_t>(in.tellg()) / sizeof(double));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(v.size() * sizeof(double)));
  return v;
}

// One epoch of the probe; rank < 0: one process at batch 32, else rank of 2 at batch 16. With
// `stop_at` > 0 the ranks stop after that step (checkpoints every 2 steps), meet, and resume
// from rank 0's checkpoint with a new trainer: `file` then receives the draws after the resume.
int noise_run(int rank, int port, const std::string& dir0, const std::string& dir,
              int64_t stop_at, const std::string& file) {
  try {
    torch::set_num_threads(1);
    auto g = at::make_generator<at::CPUGeneratorImpl>(23);
    train::TensorDataset set(torch::randn({kNoiseItems, kNoiseDim}, g, torch::kDouble),
                             torch::randn({kNoiseItems, 2}, g, torch::kDouble));
    train::TrainerOptions o;
    o.epochs = 1;
    o.batch_size = rank < 0 ? 32 : 16;
    o.seed = kNoiseSeed;
    o.progress = 0;
    o.checkpoint_every = stop_at > 0 ? 2 : 0;
    std::filesystem::create_directories(dir);
    std::shared_ptr<train::DataParallel> dp;
    if (rank >= 0) dp = rank_of_two(rank, port, "noise test");
    std::vector<torch::Tensor> drawn;
    torch::manual_seed(3);
    train::Trainer t(std::make_shared<NoiseProbeImpl>(&drawn), o, dir);
    if (dp) t.set_data_parallel(dp);
    if (stop_at > 0) t.set_step_hook([stop_at](int64_t step) { return step < stop_at; });
    t.fit(set);
    if (stop_at > 0) {
      dp->group().barrier();
      std::vector<torch::Tensor> after;
      train::Trainer resumed(std::make_shared<NoiseProbeImpl>(&after), o, dir);
      resumed.set_data_parallel(dp);
      if (!resumed.resume(dir0 + "/checkpoint.pt")) throw std::runtime_error("no checkpoint");
      resumed.fit(set);
      drawn = after;
    }
    write_draws(drawn, file);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "noise rank %d: %s\n", rank, e.what());
    return 1;
  }
}

// The stream of torch::manual_seed(seed) cut as `steps` draws of [rows, kNoiseDim].
int noise_reference(int64_t rows, int64_t steps, const std::string& file) {
  torch::set_num_threads(1);
  torch::manual_seed(kNoiseSeed);
  std::vector<torch::Tensor> draws;
  for (int64_t i = 0; i < steps; ++i) draws.push_back(torch::randn({rows, kNoiseDim}, torch::kDouble));
  write_draws(draws, file);
  return 0;
}

double largest_difference(const std::vector<double>& a, size_t a0, const std::vector<double>& b,
                          size_t b0, size_t n) {
  double worst = 0;
  for (size_t i = 0; i < n; ++i) worst = std::max(worst, std::abs(a[a0 + i] - b[b0 + i]));
  return worst;
}

// ---------------------------------------------------------------------------- train_or_reuse

// One rank of 2 making the trainings of a recipe through train_or_reuse (rank 0 in `dir0`, rank 1
// in a folder of its own): (1) a training; (2) the same again, which rank 0 finds finished and
// sends; (3) one where rank 1's data differ, which both ranks must refuse. Every check is made
// here; the status says which failed (0: none).
int reuse_run(int rank, int port, const std::string& dir0, const std::string& dir1) {
  try {
    torch::set_num_threads(1);
    dist::GroupOptions go;
    go.world_size = 2;
    go.rank = rank;
    go.master_port = port;
    go.timeout_seconds = 30;
    auto group = std::make_shared<dist::ProcessGroup>(go, "train_or_reuse test");
    train::set_process_group(group);
    auto g = at::make_generator<at::CPUGeneratorImpl>(29);
    data::Sequence q;
    q.subject = "s";
    q.id = "0";
    q.x = torch::randn({400, 6}, g);
    q.y = torch::tanh(q.x.narrow(1, 0, 3)) + 0.1 * torch::randn({400, 3}, g);
    q.speaking = torch::ones({400}, torch::kBool);
    q.valid = torch::ones({400}, torch::kBool);
    auto v = q;
    v.x = q.x.narrow(0, 0, 100).clone();
    v.y = q.y.narrow(0, 0, 100).clone();
    v.speaking = q.speaking.narrow(0, 0, 100);
    v.valid = q.valid.narrow(0, 0, 100);
    const auto model = core::ConfigNode::load_string(
        "{type: regressor, feature_dim: 6, context: 0, output_dim: 3, hidden: [16, 8]}");
    const auto options = core::ConfigNode::load_string(
        "{epochs: 3, batch_size: 16, learning_rate: 0.05, min_delta: 1.0e9, progress: 0, deterministic: true}");
    const std::string dir = rank == 0 ? dir0 : dir1;
    const auto weights = [](nn::NetworkImpl& n) {
      std::vector<torch::Tensor> w;
      for (const auto& t : n.parameters()) w.push_back(t.detach().reshape(-1));
      return torch::cat(w);
    };
    auto first = train::train_or_reuse(model, options, {q}, {v}, dir, "first");
    group->barrier();
    auto on_disk = nn::build_network(model);
    nn::load_weights(*on_disk, dir0 + "/model.pt");  // rank 0's, as it wrote it
    if (!torch::equal(weights(*first), weights(*on_disk))) return 2;
    if (rank == 1 && (std::filesystem::exists(dir1 + "/key.txt") || std::filesystem::exists(dir1 + "/checkpoint.pt")))
      return 3;
    // The same training again: rank 0's finished weights on both ranks, no training.
    torch::manual_seed(99);  // a different initialisation, if anything trained or built anew
    auto again = train::train_or_reuse(model, options, {q}, {v}, dir, "again");
    if (!torch::equal(weights(*again), weights(*first))) return 4;
    // Rank 1 with other data: refused on both ranks, naming it.
    auto other = q;
    other.y = q.y + 1;
    try {
      train::train_or_reuse(model, options, {rank == 1 ? other : q}, {v}, dir, "third");
      return 5;
    } catch (const dist::Error& e) {
      if (std::string(e.what()).find("third: rank 1 refused: its training data or settings differ "
                                     "from rank 0's") == std::string::npos) {
        std::fprintf(stderr, "reuse rank %d: %s\n", rank, e.what());
        return 6;
      }
    }
    train::set_process_group(nullptr);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "reuse rank %d: %s\n", rank, e.what());
    return 1;
  }
}

// ---------------------------------------------------------------------------- weights

// max |a − b| / max |b| over the parameters of the two runs' model.pt.
double difference(const std::string& kind, const std::string& a, const std::string& b,
                  const std::string& file_a = "model.pt") {
  auto ma = network(kind), mb = network(kind);
  nn::load_weights(*ma, a + "/" + file_a);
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

TEST_CASE("dropout and input noise draw a stream per rank; 1 process keeps the seed's stream", "[dist]") {
  motion::testing::ScratchDir scratch("dist_noise");
  const auto f = [&](const std::string& s) { return scratch.str(s); };
  const int port = free_port(), port2 = free_port();
  std::vector<pid_t> kids;
  const auto child = [&](const std::function<int()>& body) {
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) ::_exit(body());
    kids.push_back(pid);
  };
  child([&] { return noise_run(-1, 0, "", f("one"), 0, f("one.bin")); });
  child([&] { return noise_run(0, port, f("two"), f("two"), 0, f("rank0.bin")); });
  child([&] { return noise_run(1, port, f("two"), f("two_rank1"), 0, f("rank1.bin")); });
  child([&] { return noise_run(0, port2, f("cut"), f("cut"), 3, f("resumed0.bin")); });
  child([&] { return noise_run(1, port2, f("cut"), f("cut_rank1"), 3, f("resumed1.bin")); });
  child([&] { return noise_reference(32, 12, f("ref32.bin")); });
  child([&] { return noise_reference(16, 12, f("ref16.bin")); });
  REQUIRE(reap(kids, 120));
  const auto one = read_draws(f("one.bin")), r0 = read_draws(f("rank0.bin")),
             r1 = read_draws(f("rank1.bin")), c0 = read_draws(f("resumed0.bin")),
             c1 = read_draws(f("resumed1.bin")), ref32 = read_draws(f("ref32.bin")),
             ref16 = read_draws(f("ref16.bin"));
  const size_t per_step = 16 * kNoiseDim;  // one rank's draw per step
  REQUIRE(one.size() == 12 * 32 * kNoiseDim);
  REQUIRE(r0.size() == 12 * per_step);
  REQUIRE(r1.size() == r0.size());
  REQUIRE(c0.size() == 10 * per_step);  // steps 3..12 again, after the checkpoint of step 2
  REQUIRE(c1.size() == c0.size());
  // One process, and rank 0: the stream of manual_seed(seed), as the trainer drew it before.
  CHECK(largest_difference(one, 0, ref32, 0, one.size()) == 0);
  CHECK(largest_difference(r0, 0, ref16, 0, r0.size()) == 0);
  // Rank 1 draws another stream: no value of its first step equals rank 0's.
  size_t equal = 0;
  for (size_t i = 0; i < per_step; ++i) equal += r0[i] == r1[i];
  CHECK(equal == 0);
  CHECK(largest_difference(r0, 0, r1, 0, r0.size()) > 1);
  // Resumed at step 2: every rank continues its own stream exactly.
  CHECK(largest_difference(c0, 0, r0, 2 * per_step, c0.size()) == 0);
  CHECK(largest_difference(c1, 0, r1, 2 * per_step, c1.size()) == 0);
}

TEST_CASE("train_or_reuse on 2 ranks: rank 0 decides and sends; other data are refused", "[dist]") {
  motion::testing::ScratchDir scratch("dist_reuse");
  const int port = free_port();
  std::vector<pid_t> kids;
  for (int rank = 0; rank < 2; ++rank) {
    const pid_t pid = ::fork();
    REQUIRE(pid >= 0);
    if (pid == 0) ::_exit(reuse_run(rank, port, scratch.str("rank0"), scratch.str("rank1")));
    kids.push_back(pid);
  }
  // Statuses: 2 weights differ from rank 0's model.pt, 3 rank 1 wrote training state, 4 the
  // second call did not return the finished weights, 5 other data accepted, 6 unclear refusal.
  std::vector<int> statuses;
  reap(kids, 120, &statuses);
  CHECK(statuses == std::vector<int>{0, 0});
  CHECK(std::filesystem::exists(scratch.str("rank0") + "/key.txt"));
  CHECK(std::filesystem::exists(scratch.str("rank0") + "/best.pt"));
}

TEST_CASE("2 ranks at batch B/2 train the weights of 1 process at batch B (float64)", "[dist]") {
  motion::testing::ScratchDir scratch("dist_float64");
  std::vector<std::string> kinds;
  for (const auto& n : networks()) kinds.push_back(n.kind);
  // Every run forked first (per network: one process at B, one at B/2, two ranks at B/2).
  for (const auto& kind : kinds) {
    const int port = free_port();
    std::vector<pid_t> kids;
    const auto dir = [&](const std::string& s) { return scratch.str(kind + "_" + s); };
    struct Job { int64_t batch; int rank; std::string out; int port; double min_delta; };
    std::vector<Job> jobs{{kBatch, -1, dir("one"), 0, 0}, {kBatch / 2, -1, dir("half"), 0, 0},
                          {kBatch / 2, 0, dir("two"), port, 0}, {kBatch / 2, 1, dir("two_rank1"), port, 0}};
    if (kind == "fnn") {  // and a pair whose best epoch is not the last
      const int port2 = free_port();
      jobs.push_back({kBatch / 2, 0, dir("best1"), port2, 1e9});
      jobs.push_back({kBatch / 2, 1, dir("best1_rank1"), port2, 1e9});
    }
    for (const Job& j : jobs) {
      const pid_t pid = ::fork();
      REQUIRE(pid >= 0);
      if (pid == 0) ::_exit(run(kind, j.batch, j.rank, j.port, j.out, j.min_delta));
      kids.push_back(pid);
    }
    INFO(kind);
    REQUIRE(reap(kids, 120));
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
    // Rank 1 ends with rank 0's weights, bit for bit.
    CHECK(difference(kind, dir("two_rank1"), dir("two"), "final.pt") == 0);
  }
  // Epoch 1 restored as the best: rank 1, which has no best.pt, ends with it too.
  const auto fnn = [&](const std::string& s) { return scratch.str("fnn_" + s); };
  CHECK(difference("fnn", fnn("best1"), fnn("two")) > 1e-4);
  CHECK(difference("fnn", fnn("best1_rank1"), fnn("best1"), "final.pt") == 0);
}
