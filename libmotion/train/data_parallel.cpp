#include "libmotion/train/data_parallel.h"

#include <torch/torch.h>

#include <chrono>

namespace motion::train {

nn::LossTerms batch_loss(nn::NetworkImpl& m, const Batch& b) {
  return b.mask.defined() ? m.masked_loss(b.input, b.target, b.mask) : m.loss(b.input, b.target);
}

double batch_weight(const Batch& b) {
  return b.mask.defined() ? b.mask.sum().item<double>() : static_cast<double>(b.input.size(0));
}

DataParallel::DataParallel(std::shared_ptr<dist::ProcessGroup> group) : group_(std::move(group)) {
  if (!group_) throw UsageError("DataParallel: no process group");
}

int64_t DataParallel::world_size() const { return group_->world_size(); }
int64_t DataParallel::rank() const { return group_->rank(); }

int64_t DataParallel::shard_size(int64_t n) const { return n / world_size(); }

torch::Tensor DataParallel::shard(const torch::Tensor& order) const {
  const int64_t m = shard_size(order.size(0));
  return order.slice(0, rank(), rank() + m * world_size(), world_size());
}

nn::LossTerms DataParallel::loss(nn::NetworkImpl& model, const Batch& b, bool stop) {
  const bool coupled = nn::couples_batch(model);
  nn::LossTerms l;
  {
    nn::BatchShardsScope scope(coupled ? this : nullptr);
    l = batch_loss(model, b);
  }
  const double w = batch_weight(b);
  // One all-reduce of [weight, stop, weight·loss, weight·term...] per step.
  std::vector<double> v{w, stop ? 1.0 : 0.0, w * l.total.item<double>()};
  for (auto& [k, t] : l.terms) v.push_back(w * t.item<double>());
  auto s = torch::tensor(v, torch::kDouble);
  group_->all_reduce_sum({s});
  const auto sv = s.contiguous();
  const double* p = sv.data_ptr<double>();
  weight_ = p[0];
  stop_ = p[1] > 0;
  if (coupled) return l;  // already the whole minibatch's loss
  // Mean losses: Σ_r w_r·L_r / Σ_r w_r, with the gradient of this rank's w·L/Σw only.
  const double total = p[2] / weight_;
  auto local = l.total * (w / weight_);
  nn::LossTerms out;
  out.total = local + (torch::tensor(total, local.options()) - local.detach());
  size_t i = 3;
  for (auto& [k, t] : l.terms)
    out.terms.emplace_back(k, torch::tensor(p[i++] / weight_, torch::kDouble));
  return out;
}

void DataParallel::reduce_gradients(const std::vector<torch::Tensor>& params) {
  std::vector<torch::Tensor> grads;
  for (const auto& p : params)
    if (p.grad().defined()) {
      grads.push_back(p.mutable_grad());
      reduce_bytes_ += static_cast<double>(p.grad().nbytes());
    }
  const auto t0 = std::chrono::steady_clock::now();
  group_->all_reduce_sum(grads);
  reduce_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void DataParallel::reduce_sums(double& sum, double& rows, std::map<std::string, double>& terms) {
  std::vector<double> v{sum, rows};
  for (auto& [k, x] : terms) v.push_back(x);
  auto s = torch::tensor(v, torch::kDouble);
  group_->all_reduce_sum({s});
  const auto sv = s.contiguous();
  const double* p = sv.data_ptr<double>();
  sum = p[0];
  rows = p[1];
  size_t i = 2;
  for (auto& [k, x] : terms) x = p[i++];
}

std::vector<int64_t> DataParallel::gather(int64_t value) {
  auto all = group_->all_gather_rows(torch::tensor({value}, torch::kLong)).contiguous();
  return {all.data_ptr<int64_t>(), all.data_ptr<int64_t>() + all.numel()};
}

torch::Tensor DataParallel::gather_rows(const torch::Tensor& local) const {
  std::vector<int64_t> c;
  auto all = group_->all_gather_rows(local, &c).to(local.scalar_type());
  // Rows before and after this rank's are constants; this rank's rows are `local` itself.
  int64_t before = 0;
  for (int64_t r = 0; r < rank(); ++r) before += c[r];
  const int64_t after = all.size(0) - before - local.size(0);
  return torch::cat({all.narrow(0, 0, before), local, all.narrow(0, before + local.size(0), after)});
}

torch::Tensor DataParallel::sum(const torch::Tensor& local) const {
  auto total = local.detach().to(torch::kDouble).reshape({1}).clone();
  group_->all_reduce_sum({total});
  return local + (total.reshape({}).to(local.scalar_type()) - local.detach());
}

}  // namespace motion::train
