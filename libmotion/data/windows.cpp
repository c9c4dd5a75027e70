#include "libmotion/data/windows.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"

namespace motion::data {

std::string to_string(EdgeRule rule) {
  switch (rule) {
    case EdgeRule::kClamp: return "clamp";
    case EdgeRule::kZero: return "zero";
    case EdgeRule::kDrop: return "drop";
  }
  return "?";
}

EdgeRule edge_rule_from_string(const std::string& s) {
  if (s == "clamp") return EdgeRule::kClamp;
  if (s == "zero") return EdgeRule::kZero;
  if (s == "drop") return EdgeRule::kDrop;
  throw UsageError("unknown edge rule '" + s + "' (expected clamp, zero or drop)");
}

void WindowSpec::validate(const std::string& what) const {
  if (before < 0 || after < 0)
    throw ShapeError(what + ": before and after must be >= 0, got " + std::to_string(before) +
                     " and " + std::to_string(after));
}

namespace {

torch::Tensor positions(const torch::Tensor& anchors, const WindowSpec& spec) {
  auto offs = torch::arange(-spec.before, spec.after + 1, torch::kInt64);
  return anchors.to(torch::kInt64).reshape({-1, 1}) + offs.reshape({1, -1});  // [B, size]
}

}  // namespace

torch::Tensor speaking_contexts(const torch::Tensor& speaking, int64_t reach) {
  if (!speaking.defined() || speaking.dim() != 1 || speaking.scalar_type() != torch::kBool)
    throw ShapeError("speaking_contexts: the speaking mask must be [T] bool");
  if (reach < 0) throw UsageError("speaking_contexts: reach must be >= 0, got " + std::to_string(reach));
  if (reach == 0) return speaking.clone();
  // Listening frames counted with a prefix sum: t qualifies when none lies in its span.
  const int64_t n = speaking.size(0);
  auto listen = speaking.logical_not().to(torch::kInt64);
  auto cs = torch::cat({torch::zeros({1}, torch::kInt64), listen.cumsum(0)});  // [n + 1]
  auto t = torch::arange(n, torch::kInt64);
  auto lo = (t - reach).clamp(0, n), hi = (t + reach + 1).clamp(0, n);
  return (cs.index_select(0, hi) - cs.index_select(0, lo)).eq(0);
}

torch::Tensor window_inside(const torch::Tensor& anchors, const WindowSpec& spec, int64_t begin,
                            int64_t end) {
  auto pos = positions(anchors, spec);
  return pos.ge(begin).logical_and(pos.lt(end));
}

torch::Tensor gather_windows(const torch::Tensor& x, const torch::Tensor& anchors,
                             const WindowSpec& spec, EdgeRule rule, int64_t begin, int64_t end) {
  if (x.dim() != 2) throw ShapeError("gather_windows: x must be [T, F], got " + std::to_string(x.dim()) + "-D");
  if (anchors.dim() != 1) throw ShapeError("gather_windows: anchors must be [B]");
  spec.validate();
  const int64_t T = x.size(0);
  if (end < 0) end = T;
  if (begin < 0 || end > T || begin >= end)
    throw ShapeError("gather_windows: segment [" + std::to_string(begin) + ", " +
                     std::to_string(end) + ") is not inside the " + std::to_string(T) + " frames");
  auto a = anchors.to(torch::kInt64);
  if (a.numel() > 0 && (a.min().item<int64_t>() < begin || a.max().item<int64_t>() >= end))
    throw ShapeError("gather_windows: an anchor lies outside its segment");
  auto pos = positions(a, spec);
  auto inside = pos.ge(begin).logical_and(pos.lt(end));
  if (rule == EdgeRule::kDrop && a.numel() > 0 && !inside.all().item<bool>())
    throw ShapeError("gather_windows: a window crosses the segment edge under the drop rule");
  auto idx = pos.clamp(begin, end - 1);
  auto out = x.index_select(0, idx.reshape({-1})).reshape({a.size(0), spec.size(), x.size(1)});
  if (rule == EdgeRule::kZero) out = out * inside.unsqueeze(-1).to(out.dtype());
  return out;
}

std::vector<int64_t> anchor_frames(int64_t begin, int64_t end, const WindowSpec& spec, int64_t hop,
                                   EdgeRule rule, const torch::Tensor& keep) {
  if (hop < 1) throw ShapeError("anchor_frames: hop must be >= 1");
  spec.validate();
  int64_t first = begin, last = end;  // [first, last)
  if (rule == EdgeRule::kDrop) {
    first = begin + spec.before;
    last = end - spec.after;
  }
  const bool* k = nullptr;
  torch::Tensor kc;
  if (keep.defined()) {
    kc = keep.to(torch::kBool).contiguous();
    if (kc.dim() != 1 || kc.size(0) < end)
      throw ShapeError("anchor_frames: keep mask must be [T] with T >= segment end");
    k = kc.data_ptr<bool>();
  }
  std::vector<int64_t> out;
  for (int64_t t = first; t < last; t += hop) {
    if (k && !k[t]) continue;
    out.push_back(t);
  }
  return out;
}

std::vector<int64_t> block_starts(int64_t begin, int64_t end, int64_t length, int64_t hop,
                                  bool cover_end) {
  if (length < 1 || hop < 1) throw ShapeError("block_starts: length and hop must be >= 1");
  std::vector<int64_t> out;
  for (int64_t s = begin; s + length <= end; s += hop) out.push_back(s);
  if (cover_end && !out.empty() && out.back() + length < end) out.push_back(end - length);
  return out;
}

std::vector<Chunk> sequence_chunks(int64_t begin, int64_t end, int64_t length, int64_t min_length) {
  if (length < 1) throw ShapeError("sequence_chunks: length must be >= 1");
  std::vector<Chunk> out;
  for (int64_t s = begin; s < end; s += length) {
    const int64_t e = std::min(end, s + length);
    if (e - s < min_length) break;
    out.push_back({s, e, s == begin});
  }
  return out;
}

}  // namespace motion::data
