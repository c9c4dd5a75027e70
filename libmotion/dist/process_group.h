#pragma once
// A group of training processes (ranks) on one or several machines, over PyTorch's c10d with
// the Gloo backend (docs/distributed.md): TCPStore rendezvous at MASTER_ADDR:MASTER_PORT,
// then Gloo's TCP pair connections between every two ranks. c10d and Gloo stay inside
// process_group.cpp (pimpl), so this header costs no more than the tensor types.
//
// The group is made either from torchrun's environment (RANK, WORLD_SIZE, LOCAL_RANK,
// MASTER_ADDR, MASTER_PORT; TORCHELASTIC_USE_AGENT_STORE=True when torchrun's agent hosts the
// store) or from explicit values (`motion train --world-size N --rank R --master host:port`).
//
// Faults: every store and collective operation waits at most `timeout_seconds`; a rank that
// stops (killed, crashed, refused) makes the others throw dist::Error within that bound
// (sooner when its sockets close), naming this rank, the operation and, when it is known, the
// peer. At rendezvous each rank publishes a fingerprint (a hash of its configuration and
// data); a rank whose fingerprint differs from rank 0's is refused on every rank, by name.
#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "libmotion/core/error.h"

namespace motion::dist {

// A failure of the group: rendezvous, a refused rank, a collective that failed or timed out.
class Error : public motion::Error {
 public:
  explicit Error(const std::string& message) : motion::Error(message) {}
};

struct GroupOptions {
  int world_size = 1;
  int rank = 0;
  int local_rank = 0;               // rank within this machine (informational)
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;          // the TCPStore's port on the master host
  double timeout_seconds = 60;      // store waits and every collective
  bool agent_store = false;         // the store is torchrun's agent's: every rank is a client
  std::string store_prefix;         // key prefix in an agent store ("/worker/attempt_N")

  bool distributed() const { return world_size > 1; }
  // UsageError naming the offending field.
  void validate() const;
  // The values torchrun sets. Returns world_size 1 when WORLD_SIZE is unset; UsageError naming
  // the variable when one is malformed or missing.
  static GroupOptions from_env();
  // "host:port" (UsageError otherwise).
  void set_master(const std::string& host_port);
  std::string to_string() const;
};

class ProcessGroup {
 public:
  // Rendezvous (blocks until every rank has joined, or timeout_seconds): rank 0 hosts the
  // TCPStore unless agent_store; every rank publishes `fingerprint`; a mismatch with rank 0's is
  // a dist::Error on every rank naming the refused rank (`what` says what was compared, e.g.
  // "configuration and corpus"). Then the Gloo connections. Also tags this process's log
  // lines with "[rank R/W]".
  ProcessGroup(const GroupOptions& options, const std::string& fingerprint,
               const std::string& what = "configuration");
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const;
  int world_size() const;
  const GroupOptions& options() const;

  // Sums `tensors` over the ranks, in place. They are flattened into buckets of at most
  // `bucket_bytes` (same dtype per bucket), each bucket all-reduced at once, and copied back.
  // Every rank must pass the same shapes and dtypes in the same order.
  void all_reduce_sum(const std::vector<torch::Tensor>& tensors,
                      int64_t bucket_bytes = 4 << 20);
  // Every rank's `local` [b_r, ...] stacked along dim 0 in rank order (b_r may differ between
  // ranks; the other dims may not). The result is a new tensor without autograd history;
  // `counts`, when given, receives every rank's b_r.
  torch::Tensor all_gather_rows(const torch::Tensor& local, std::vector<int64_t>* counts = nullptr);
  // Rank `root`'s bytes on every rank (others' `bytes` are replaced).
  void broadcast_bytes(std::string& bytes, int root = 0);
  void barrier();

  // Time spent inside collectives since the last call (seconds) and bytes all-reduced.
  double take_comm_seconds();
  double comm_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace motion::dist
