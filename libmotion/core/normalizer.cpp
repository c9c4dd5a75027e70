#include "libmotion/core/normalizer.h"

#include <torch/torch.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"

namespace motion::core {
namespace {

std::string extension(const std::string& path) { return std::filesystem::path(path).extension().string(); }

torch::ScalarType out_dtype(const torch::Tensor& x, std::optional<torch::ScalarType> dtype) {
  if (dtype) return *dtype;
  return x.is_floating_point() ? x.scalar_type() : torch::kFloat32;
}

// The rows of x [..., D] where mask [...] is true: [N, D].
torch::Tensor masked_rows(const torch::Tensor& x, const torch::Tensor& mask, const std::string& what) {
  if (!x.defined() || x.dim() < 1) throw ShapeError(what + ": frames must be [..., D]");
  if (!mask.defined() || mask.sizes() != x.sizes().slice(0, x.dim() - 1))
    throw ShapeError(what + ": mask of shape " + (mask.defined() ? c10::str(mask.sizes()) : std::string("none")) +
                     " for frames of shape " + c10::str(x.sizes()) + " (expected the frames' shape without D)");
  return x.index({mask.to(torch::kBool)});
}

}  // namespace

Normalizer::Normalizer(torch::Tensor mean, torch::Tensor std) {
  if (!mean.defined() || !std.defined() || mean.dim() != 1 || std.sizes() != mean.sizes())
    throw ShapeError("Normalizer: mean and std must both be [D]");
  mean_ = mean.to(torch::kFloat64).contiguous();
  std_ = std.to(torch::kFloat64).contiguous();
  if (!(std_ > 0).all().item<bool>() || !torch::isfinite(std_).all().item<bool>() ||
      !torch::isfinite(mean_).all().item<bool>())
    throw ShapeError("Normalizer: std must be positive and finite, mean finite");
}

void Normalizer::accumulate(const torch::Tensor& x) {
  if (!x.defined() || x.dim() < 1) throw ShapeError("Normalizer: frames must be [..., D]");
  torch::Tensor f = x.reshape({-1, x.size(-1)}).to(torch::kFloat64);
  if (acc_mean_.defined() && f.size(1) != acc_mean_.size(0))
    throw ShapeError("Normalizer: frames have " + std::to_string(f.size(1)) +
                     " dimensions, earlier ones " + std::to_string(acc_mean_.size(0)));
  const int64_t n = f.size(0);
  if (n == 0) return;
  if (!torch::isfinite(f).all().item<bool>()) throw ShapeError("Normalizer: frames contain NaN or inf");
  torch::Tensor m = f.mean(0);
  torch::Tensor v = f.var(0, /*unbiased=*/false);
  if (!acc_mean_.defined()) {
    acc_mean_ = m;
    acc_var_ = v;
    count_ = n;
    return;
  }
  // Chan et al.: M2 = M2_a + M2_b + delta^2 n_a n_b / n, with M2 = n var.
  const double na = double(count_), nb = double(n), nt = na + nb;
  torch::Tensor delta = m - acc_mean_;
  acc_mean_ = acc_mean_ + delta * (nb / nt);
  acc_var_ = acc_var_ * (na / nt) + v * (nb / nt) + delta.square() * (na * nb / (nt * nt));
  count_ += n;
}

void Normalizer::accumulate(const torch::Tensor& x, const torch::Tensor& mask) {
  accumulate(masked_rows(x, mask, "Normalizer"));
}

void Normalizer::finalize(double min_std) {
  if (!acc_mean_.defined() || count_ == 0) throw ShapeError("Normalizer: no frames to fit on");
  mean_ = acc_mean_.clone();
  torch::Tensor s = acc_var_.sqrt();
  std_ = torch::where(s < min_std, torch::ones_like(s), s);
}

Normalizer Normalizer::fit(const torch::Tensor& x, double min_std) {
  Normalizer n;
  n.accumulate(x);
  n.finalize(min_std);
  return n;
}

Normalizer Normalizer::fit(const std::vector<torch::Tensor>& frames, const std::vector<torch::Tensor>& masks,
                           double min_std) {
  if (frames.empty()) throw ShapeError("Normalizer::fit: no sequences");
  std::vector<torch::Tensor> rows;
  for (size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    const std::string what = "Normalizer::fit: sequence " + std::to_string(i);
    if (!f.defined() || f.dim() != 2)
      throw ShapeError(what + " must be [T, D], got " + (f.defined() ? c10::str(f.sizes()) : std::string("none")));
    if (f.size(1) != frames.front().size(1))
      throw ShapeError(what + " has " + std::to_string(f.size(1)) + " dimensions, sequence 0 " +
                       std::to_string(frames.front().size(1)));
    const auto d = f.to(torch::kFloat64);
    rows.push_back(i < masks.size() && masks[i].defined() ? masked_rows(d, masks[i], what) : d);
  }
  const torch::Tensor all = torch::cat(rows);
  if (all.size(0) < 2)
    throw ShapeError("Normalizer::fit: " + std::to_string(all.size(0)) + " frame(s) to fit on, at least 2 needed");
  Normalizer n;
  n.accumulate(all);
  n.finalize(min_std);
  return n;
}

void Normalizer::check(const torch::Tensor& x, const char* what) const {
  if (!fitted()) throw ShapeError(std::string("Normalizer::") + what + ": not fitted");
  if (!x.defined() || x.dim() < 1 || x.size(-1) != mean_.size(0))
    throw ShapeError(std::string("Normalizer::") + what + ": input has " +
                     (x.defined() && x.dim() >= 1 ? std::to_string(x.size(-1)) : std::string("no")) +
                     " dimensions, the normaliser " + std::to_string(mean_.size(0)));
}

torch::Tensor Normalizer::apply(const torch::Tensor& x, std::optional<torch::ScalarType> dtype) const {
  check(x, "apply");
  return ((x.to(torch::kFloat64) - mean_) / std_).to(out_dtype(x, dtype));
}

torch::Tensor Normalizer::invert(const torch::Tensor& y, std::optional<torch::ScalarType> dtype) const {
  check(y, "invert");
  return (y.to(torch::kFloat64) * std_ + mean_).to(out_dtype(y, dtype));
}

void Normalizer::save(const std::string& path) const {
  if (!fitted()) throw ShapeError("Normalizer::save: not fitted");
  const std::string ext = extension(path);
  if (ext == ".npy") {
    write_npy(path, torch::stack({mean_, std_}));
  } else if (ext == ".json") {
    nlohmann::json j;
    std::vector<double> m(mean_.data_ptr<double>(), mean_.data_ptr<double>() + mean_.numel());
    std::vector<double> s(std_.data_ptr<double>(), std_.data_ptr<double>() + std_.numel());
    j["mean"] = m;
    j["std"] = s;
    j["count"] = count_;
    const std::string text = j.dump(1) + "\n";
    write_file_atomic(path, [&](std::ostream& o) { o << text; });
  } else {
    throw IoError(path, "normaliser files are .json or .npy");
  }
}

Normalizer Normalizer::load(const std::string& path) {
  const std::string ext = extension(path);
  Normalizer n;
  if (ext == ".npy") {
    torch::Tensor t = read_npy(path);
    if (t.dim() != 2 || t.size(0) != 2 || t.size(1) < 1)
      throw ParseError(path, 0, "normaliser .npy must be [2, D] (row 0 mean, row 1 std)");
    try {
      n = Normalizer(t[0], t[1]);
    } catch (const ShapeError& e) {
      throw ParseError(path, 0, e.what());
    }
    return n;
  }
  if (ext != ".json") throw IoError(path, "normaliser files are .json or .npy");
  const std::string text = read_file(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, or out_of_range for 1e999
    throw ParseError(path, 0, std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("mean") || !j.contains("std"))
    throw ParseError(path, 0, "normaliser JSON needs \"mean\" and \"std\"");
  for (const auto& [key, value] : j.items())
    if (key != "mean" && key != "std" && key != "count")
      throw ParseError(path, 0, "unknown key \"" + key + "\" in normaliser JSON");
  std::vector<double> m, s;
  try {
    m = j["mean"].get<std::vector<double>>();
    s = j["std"].get<std::vector<double>>();
  } catch (const nlohmann::json::exception&) {
    throw ParseError(path, 0, "\"mean\" and \"std\" must be arrays of numbers");
  }
  if (m.empty() || m.size() != s.size())
    throw ParseError(path, 0, "\"mean\" (" + std::to_string(m.size()) + ") and \"std\" (" +
                                  std::to_string(s.size()) + ") must be non-empty and equally long");
  try {
    n = Normalizer(torch::tensor(m, torch::kFloat64), torch::tensor(s, torch::kFloat64));
  } catch (const ShapeError& e) {
    throw ParseError(path, 0, e.what());
  }
  if (j.contains("count") && j["count"].is_number_integer()) n.count_ = j["count"].get<int64_t>();
  return n;
}

}  // namespace motion::core
