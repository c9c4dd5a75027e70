#include "libmotion/nn/weights.h"

#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"

namespace motion::nn {

void save_weights(torch::nn::Module& model, const std::string& path) {
  torch::serialize::OutputArchive ar;
  model.save(ar);
  core::AtomicOutput out(path);
  ar.save_to(out.temp_path());
  out.commit();
}

void load_weights(torch::nn::Module& model, const std::string& path) {
  if (!std::filesystem::exists(path)) throw IoError(path, "no such file");
  // torch::nn::Module::load replaces each tensor with the file's, whatever its shape. Keep the
  // model's tensors (shallow: their storage) to compare shapes and to restore them on failure,
  // so that a mismatch leaves the model as it was.
  // (detach() shares the storage and keeps the shape; set_ in load swaps the model tensor's own.)
  std::vector<std::pair<std::string, torch::Tensor>> before;
  for (const auto& p : model.named_parameters()) before.emplace_back(p.key(), p.value().detach());
  for (const auto& b : model.named_buffers()) before.emplace_back(b.key(), b.value().detach());
  auto current = [&model]() {
    std::vector<torch::Tensor> t;
    for (const auto& p : model.named_parameters()) t.push_back(p.value());
    for (const auto& b : model.named_buffers()) t.push_back(b.value());
    return t;
  };
  auto restore = [&]() {
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> now = current();
    for (size_t i = 0; i < now.size() && i < before.size(); ++i) now[i].set_(before[i].second);
  };
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path);
    model.load(ar);
  } catch (const c10::Error& e) {
    restore();
    std::string what = e.what_without_backtrace();
    if (auto nl = what.find('\n'); nl != std::string::npos) what = what.substr(0, nl);
    throw IoError(path, "not a compatible weights file: " + what);
  }
  const std::vector<torch::Tensor> now = current();
  for (size_t i = 0; i < now.size(); ++i)
    if (!now[i].sizes().equals(before[i].second.sizes())) {
      const std::string message = "tensor '" + before[i].first + "' has shape " + c10::str(now[i].sizes()) +
                                  " in the file, the model expects " + c10::str(before[i].second.sizes()) +
                                  " (weights of another architecture)";
      restore();
      throw IoError(path, message);
    }
}

}  // namespace motion::nn
