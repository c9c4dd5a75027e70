#include "libmotion/nn/grad_buffers.h"

#include <torch/torch.h>

#include <mutex>
#include <unordered_map>
#include <utility>

namespace motion::nn::grad_buffers {

namespace {

struct Entry {
  c10::weak_intrusive_ptr<c10::TensorImpl> weight;
  torch::Tensor buffer;  // undefined while handed out
};

// One store per process, never destroyed: buffers still kept at exit are not freed after
// LibTorch's allocators may have been torn down.
struct Store {
  std::mutex mutex;
  std::unordered_map<const c10::TensorImpl*, Entry> entries;
};
Store& store() {
  static Store* s = new Store;
  return *s;
}

// Drops the entries, and buffers, of weights that have been freed. (The weak reference keeps a
// freed weight's TensorImpl allocated, so its address is not reused while its entry exists.)
void prune() {
  auto& entries = store().entries;
  for (auto it = entries.begin(); it != entries.end();)
    it = it->second.weight.expired() ? entries.erase(it) : std::next(it);
}

// The entry of `weight`, else nullptr. (A live entry at this address is this weight's: see prune.)
Entry* find(const torch::Tensor& weight) {
  auto& entries = store().entries;
  auto it = entries.find(weight.unsafeGetTensorImpl());
  return it == entries.end() || it->second.weight.expired() ? nullptr : &it->second;
}

bool fits(const torch::Tensor& buffer, const torch::Tensor& weight) {
  return buffer.defined() && buffer.sizes() == weight.sizes() &&
         buffer.scalar_type() == weight.scalar_type() && buffer.device() == weight.device() &&
         buffer.is_contiguous();
}

}  // namespace

torch::Tensor take(const torch::Tensor& weight) {
  if (!weight.defined() || !weight.is_leaf()) return {};
  std::lock_guard<std::mutex> lock(store().mutex);
  Entry* e = find(weight);
  if (!e) {
    prune();
    store().entries.insert_or_assign(
        weight.unsafeGetTensorImpl(),
        Entry{c10::weak_intrusive_ptr<c10::TensorImpl>(weight.getIntrusivePtr()), {}});
    return {};
  }
  torch::Tensor out = std::exchange(e->buffer, torch::Tensor());
  return fits(out, weight) ? out : torch::Tensor();
}

bool wanted(const torch::Tensor& weight) {
  if (!weight.defined()) return false;
  std::lock_guard<std::mutex> lock(store().mutex);
  return find(weight) != nullptr;
}

void give(const torch::Tensor& weight, torch::Tensor zeroed) {
  if (!weight.defined() || !fits(zeroed, weight)) return;
  std::lock_guard<std::mutex> lock(store().mutex);
  prune();
  if (Entry* e = find(weight)) e->buffer = std::move(zeroed);
}

void clear() {
  std::lock_guard<std::mutex> lock(store().mutex);
  store().entries.clear();
}

size_t kept() {
  std::lock_guard<std::mutex> lock(store().mutex);
  size_t n = 0;
  for (const auto& [impl, e] : store().entries) n += e.buffer.defined() ? 1 : 0;
  return n;
}

}  // namespace motion::nn::grad_buffers
