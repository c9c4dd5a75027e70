#include "libmotion/dist/process_group.h"

// USE_C10D_GLOO comes with the torch target (Debian's libtorch is built with Gloo).
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/torch.h>

#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <sstream>

namespace motion::dist {

// ---------------------------------------------------------------------------- options

void GroupOptions::validate() const {
  if (world_size < 1) throw UsageError("world size must be >= 1, got " + std::to_string(world_size));
  if (rank < 0 || rank >= world_size)
    throw UsageError("rank must be in [0, " + std::to_string(world_size) + "), got " +
                     std::to_string(rank));
  if (master_port < 1 || master_port > 65535)
    throw UsageError("master port must be in 1..65535, got " + std::to_string(master_port));
  if (master_addr.empty()) throw UsageError("master address is empty");
  if (!(timeout_seconds > 0)) throw UsageError("timeout must be > 0 seconds");
}

namespace {

int env_int(const char* name, bool required, int fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') {
    if (required) throw UsageError(std::string(name) + " is not set (torchrun sets it)");
    return fallback;
  }
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (*end != '\0' || x < 0 || x > 1 << 30)
    throw UsageError(std::string(name) + "=" + v + ": not a non-negative integer");
  return static_cast<int>(x);
}

}  // namespace

GroupOptions GroupOptions::from_env() {
  GroupOptions o;
  if (std::getenv("WORLD_SIZE") == nullptr) return o;
  o.world_size = env_int("WORLD_SIZE", true, 1);
  o.rank = env_int("RANK", true, 0);
  o.local_rank = env_int("LOCAL_RANK", false, 0);
  if (o.world_size > 1) {
    const char* a = std::getenv("MASTER_ADDR");
    if (a == nullptr || *a == '\0') throw UsageError("MASTER_ADDR is not set (torchrun sets it)");
    o.master_addr = a;
    o.master_port = env_int("MASTER_PORT", true, 0);
  }
  // torchrun's static rendezvous: its agent hosts the store and every worker is a client, under
  // a prefix per restart (as torch.distributed's env:// rendezvous does).
  const char* agent = std::getenv("TORCHELASTIC_USE_AGENT_STORE");
  if (agent != nullptr && std::string(agent) == "True") {
    o.agent_store = true;
    o.store_prefix = "/worker/attempt_" + std::to_string(env_int("TORCHELASTIC_RESTART_COUNT", false, 0));
  }
  o.validate();
  return o;
}

void GroupOptions::set_master(const std::string& hp) {
  const auto colon = hp.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == hp.size())
    throw UsageError("--master " + hp + ": expected host:port");
  master_addr = hp.substr(0, colon);
  const std::string port = hp.substr(colon + 1);
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (*end != '\0' || p < 1 || p > 65535) throw UsageError("--master " + hp + ": bad port " + port);
  master_port = static_cast<int>(p);
}

std::string GroupOptions::to_string() const {
  std::ostringstream s;
  s << "rank " << rank << " of " << world_size << " (local rank " << local_rank << "), master "
    << master_addr << ":" << master_port << (agent_store ? " (torchrun agent store)" : "")
    << ", timeout " << timeout_seconds << " s";
  return s.str();
}

// ---------------------------------------------------------------------------- group

struct ProcessGroup::Impl {
  GroupOptions o;
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
  double comm_seconds = 0;
  double comm_bytes = 0;

  std::string who() const {
    return "rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size);
  }
  std::string peer() const {
    return o.world_size == 2 ? "rank " + std::to_string(1 - o.rank) : "a peer rank";
  }
  // Waits for a collective; its failure (a peer that stopped, a timeout) as a dist::Error.
  void wait(const c10::intrusive_ptr<c10d::Work>& work, const char* op) {
    const auto t0 = std::chrono::steady_clock::now();
    try {
      work->wait();
    } catch (const std::exception& e) {
      std::string msg = e.what();
      if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
      throw Error(who() + ": " + op + " failed (" + msg + "): " + peer() +
                  " stopped, failed or is unreachable, or did not answer within " +
                  std::to_string(static_cast<int>(o.timeout_seconds)) + " s; see its log");
    }
    comm_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  std::vector<uint8_t> get(const std::string& key, const std::string& missing) {
    try {
      return store->get(key);
    } catch (const std::exception& e) {
      std::string msg = e.what();
      if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
      throw Error(who() + ": rendezvous at " + o.master_addr + ":" + std::to_string(o.master_port) +
                  " failed: " + missing + " (" + msg + ")");
    }
  }
};

namespace {

std::vector<uint8_t> bytes_of(const std::string& s) { return {s.begin(), s.end()}; }
std::string string_of(const std::vector<uint8_t>& b) { return {b.begin(), b.end()}; }

std::shared_ptr<::gloo::transport::Device> make_device(const GroupOptions& o) {
  // As torch.distributed does: GLOO_SOCKET_IFNAME names the interface; otherwise the address
  // this host's name resolves to (loopback when the master is on loopback).
  if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname != nullptr && *ifname) {
    std::string first(ifname);
    if (auto c = first.find(','); c != std::string::npos) first.resize(c);
    return c10d::ProcessGroupGloo::createDeviceForInterface(first);
  }
  if (o.master_addr == "127.0.0.1" || o.master_addr == "localhost")
    return c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1");
  return c10d::ProcessGroupGloo::createDefaultDevice();
}

}  // namespace

ProcessGroup::ProcessGroup(const GroupOptions& options, const std::string& fingerprint,
                           const std::string& what)
    : impl_(std::make_unique<Impl>()) {
  auto& d = *impl_;
  d.o = options;
  d.o.validate();
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(d.o.timeout_seconds * 1000));
  {
    auto logger = spdlog::default_logger();
    logger->set_pattern("[%H:%M:%S] [rank " + std::to_string(d.o.rank) + "/" +
                        std::to_string(d.o.world_size) + "] %^%l%$: %v");
  }
  spdlog::info("dist: joining as {}", d.o.to_string());
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(d.o.master_port);
    so.isServer = d.o.rank == 0 && !d.o.agent_store;
    so.numWorkers = d.o.agent_store ? c10::nullopt : c10::optional<size_t>(d.o.world_size);
    so.waitWorkers = !d.o.agent_store;
    so.timeout = timeout;
    so.multiTenant = false;
    c10::intrusive_ptr<c10d::Store> tcp = c10::make_intrusive<c10d::TCPStore>(d.o.master_addr, so);
    d.store = tcp;
    if (!d.o.store_prefix.empty())
      d.store = c10::make_intrusive<c10d::PrefixStore>(d.o.store_prefix, tcp);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    throw Error(d.who() + ": rendezvous at " + d.o.master_addr + ":" +
                std::to_string(d.o.master_port) + " failed within " +
                std::to_string(static_cast<int>(d.o.timeout_seconds)) + " s (" + msg +
                "); " + (d.o.rank == 0 ? "not every rank joined" : "rank 0 is not reachable") +
                " (see docs/distributed.md)");
  }
  // Fingerprints: rank 0 compares them all and publishes one verdict that every rank reads, so
  // that a refused rank is named identically everywhere.
  const std::string key = "motion/fingerprint/";
  d.store->set(key + std::to_string(d.o.rank), bytes_of(fingerprint));
  std::string verdict;
  if (d.o.rank == 0) {
    std::vector<int> refused;
    for (int r = 1; r < d.o.world_size; ++r)
      if (string_of(d.get(key + std::to_string(r), "rank " + std::to_string(r) +
                                                       " did not publish its fingerprint")) !=
          fingerprint)
        refused.push_back(r);
    if (refused.empty()) {
      verdict = "ok";
    } else {
      verdict = "rank";
      for (size_t i = 0; i < refused.size(); ++i)
        verdict += (i ? ", " : " ") + std::to_string(refused[i]);
      verdict += " refused: its " + what + " differs from rank 0's (fingerprint " +
                 fingerprint.substr(0, 12) + "); start every rank with the same configuration "
                 "and data";
    }
    d.store->set("motion/verdict", bytes_of(verdict));
  } else {
    verdict = string_of(d.get("motion/verdict", "no verdict from rank 0"));
  }
  d.store->add("motion/read_verdict", 1);
  if (verdict != "ok") {
    // Rank 0 hosts the store: it waits (briefly) until every rank has read the verdict.
    if (d.o.rank == 0 && !d.o.agent_store) {
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (d.store->add("motion/read_verdict", 0) < d.o.world_size &&
             std::chrono::steady_clock::now() < until)
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    throw Error(d.who() + ": " + verdict);
  }
  try {
    auto go = c10d::ProcessGroupGloo::Options::create(timeout);
    go->devices.push_back(make_device(d.o));
    go->threads = 2;
    d.pg = c10::make_intrusive<c10d::ProcessGroupGloo>(
        c10::make_intrusive<c10d::PrefixStore>("motion/gloo", d.store), d.o.rank,
        d.o.world_size, go);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    throw Error(d.who() + ": Gloo connections failed (" + msg +
                "); check that the ranks can reach each other (docs/distributed.md: ports)");
  }
  spdlog::info("dist: {} ranks joined; {} fingerprints agree", d.o.world_size, what);
}

ProcessGroup::~ProcessGroup() = default;

int ProcessGroup::rank() const { return impl_->o.rank; }
int ProcessGroup::world_size() const { return impl_->o.world_size; }
const GroupOptions& ProcessGroup::options() const { return impl_->o; }

void ProcessGroup::all_reduce_sum(const std::vector<torch::Tensor>& tensors, int64_t bucket_bytes) {
  auto& d = *impl_;
  size_t i = 0;
  while (i < tensors.size()) {
    // One bucket: consecutive tensors of one dtype up to bucket_bytes (at least one tensor).
    const auto dtype = tensors[i].scalar_type();
    size_t j = i;
    int64_t bytes = 0;
    while (j < tensors.size() && tensors[j].scalar_type() == dtype &&
           (j == i || bytes + tensors[j].nbytes() <= static_cast<size_t>(bucket_bytes))) {
      bytes += static_cast<int64_t>(tensors[j].nbytes());
      ++j;
    }
    std::vector<torch::Tensor> flat;
    if (j == i + 1 && tensors[i].is_contiguous()) {
      flat.push_back(tensors[i]);  // reduced in place
    } else {
      std::vector<torch::Tensor> parts;
      for (size_t k = i; k < j; ++k) parts.push_back(tensors[k].reshape(-1));
      flat.push_back(torch::cat(parts));
    }
    d.wait(d.pg->allreduce(flat), "gradient all-reduce");
    d.comm_bytes += static_cast<double>(bytes);
    if (flat[0].data_ptr() != tensors[i].data_ptr() || j != i + 1) {
      int64_t off = 0;
      for (size_t k = i; k < j; ++k) {
        const int64_t n = tensors[k].numel();
        tensors[k].view(-1).copy_(flat[0].narrow(0, off, n));
        off += n;
      }
    }
    i = j;
  }
}

torch::Tensor ProcessGroup::all_gather_rows(const torch::Tensor& local_in,
                                            std::vector<int64_t>* counts_out) {
  auto& d = *impl_;
  const int w = d.o.world_size;
  auto local = local_in.detach().contiguous();
  if (local.dim() < 1) throw ShapeError("all_gather_rows: needs at least one dimension");
  std::vector<torch::Tensor> counts{torch::zeros({w}, torch::kLong)};
  counts[0][d.o.rank] = local.size(0);
  d.wait(d.pg->allreduce(counts), "all-gather (row counts)");
  const auto c = counts[0].contiguous();
  const auto* cp = c.data_ptr<int64_t>();
  int64_t most = 0;
  for (int r = 0; r < w; ++r) most = std::max(most, cp[r]);
  if (counts_out != nullptr) counts_out->assign(cp, cp + w);
  auto padded = local;
  if (local.size(0) < most) {
    auto sizes = local.sizes().vec();
    sizes[0] = most - local.size(0);
    padded = torch::cat({local, torch::zeros(sizes, local.options())});
  }
  std::vector<torch::Tensor> in{padded};
  std::vector<std::vector<torch::Tensor>> out(1);
  for (int r = 0; r < w; ++r) out[0].push_back(torch::empty_like(padded));
  d.wait(d.pg->allgather(out, in), "all-gather");
  std::vector<torch::Tensor> parts;
  for (int r = 0; r < w; ++r) parts.push_back(out[0][static_cast<size_t>(r)].narrow(0, 0, cp[r]));
  return torch::cat(parts);
}

void ProcessGroup::broadcast_bytes(std::string& bytes, int root) {
  auto& d = *impl_;
  std::vector<torch::Tensor> size{torch::tensor({static_cast<int64_t>(bytes.size())}, torch::kLong)};
  c10d::BroadcastOptions bo;
  bo.rootRank = root;
  d.wait(d.pg->broadcast(size, bo), "broadcast (size)");
  const int64_t n = size[0].item<int64_t>();
  std::vector<torch::Tensor> data{torch::empty({std::max<int64_t>(n, 1)}, torch::kUInt8)};
  if (d.o.rank == root && n > 0) std::memcpy(data[0].data_ptr(), bytes.data(), static_cast<size_t>(n));
  d.wait(d.pg->broadcast(data, bo), "broadcast");
  if (d.o.rank != root)
    bytes.assign(static_cast<const char*>(data[0].data_ptr()), static_cast<size_t>(n));
}

void ProcessGroup::barrier() {
  auto& d = *impl_;
  d.wait(d.pg->barrier(), "barrier");
}

double ProcessGroup::take_comm_seconds() {
  const double s = impl_->comm_seconds;
  impl_->comm_seconds = 0;
  return s;
}

double ProcessGroup::comm_bytes() const { return impl_->comm_bytes; }

}  // namespace motion::dist
