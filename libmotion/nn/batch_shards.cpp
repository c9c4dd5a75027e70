#include "libmotion/nn/batch_shards.h"

#include <torch/torch.h>

namespace motion::nn {

namespace {
thread_local const BatchShards* g_shards = nullptr;
}  // namespace

const BatchShards* current_batch_shards() { return g_shards; }

BatchShardsScope::BatchShardsScope(const BatchShards* shards) : previous_(g_shards) {
  g_shards = shards;
}
BatchShardsScope::~BatchShardsScope() { g_shards = previous_; }

bool couples_batch(const NetworkImpl& network) {
  const auto k = network.kind();
  return k == "cccae" || k == "double_dcccae";
}

torch::Tensor gather_rows(const torch::Tensor& local) {
  return g_shards != nullptr ? g_shards->gather_rows(local) : local;
}

torch::Tensor sharded_reconstruction_error(const torch::Tensor& recon, const torch::Tensor& input,
                                           bool sum) {
  auto e = (recon - input).pow(2);
  if (g_shards == nullptr) return sum ? e.sum() : e.mean();
  auto total = g_shards->sum(e.sum());
  if (sum) return total;
  return total / g_shards->sum(torch::tensor(static_cast<double>(input.numel()), total.options()));
}

}  // namespace motion::nn
