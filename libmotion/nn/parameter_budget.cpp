#include "libmotion/nn/parameter_budget.h"

#include <limits>

#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"

namespace motion::nn {

namespace {

constexpr int64_t kMax = std::numeric_limits<int64_t>::max();

int64_t mul_sat(int64_t a, int64_t b) {
  int64_t r;
  return __builtin_mul_overflow(a, b, &r) ? kMax : r;
}

int64_t add_sat(int64_t a, int64_t b) {
  int64_t r;
  return __builtin_add_overflow(a, b, &r) ? kMax : r;
}

}  // namespace

void ParameterBudget::add(int64_t n) { count_ = add_sat(count_, n); }

ParameterBudget& ParameterBudget::linear(int64_t in, int64_t out) {
  add(mul_sat(add_sat(in, 1), out));
  return *this;
}

ParameterBudget& ParameterBudget::lstm(int64_t in, int64_t hidden) {
  add(mul_sat(mul_sat(4, hidden), add_sat(add_sat(in, hidden), 2)));
  return *this;
}

void ParameterBudget::check() const {
  const int64_t limit = core::input_limits().network_parameters;
  if (count_ <= limit) return;
  const std::string what = count_ == kMax ? "parameter count (over 2^63)" : "parameter count";
  throw UsageError(module_ + ": " +
                   core::limit_message(what, count_, limit, "MOTION_MAX_NETWORK_PARAMETERS"));
}

int64_t checked_size(int64_t a, int64_t b, const std::string& what) {
  int64_t r;
  if (a < 0 || b < 0 || __builtin_mul_overflow(a, b, &r))
    throw UsageError(what + ": " + std::to_string(a) + " x " + std::to_string(b) + " is not a layer size");
  return r;
}

int64_t window_frames(int64_t context, const std::string& what) {
  return checked_size(2, context, what) + 1;  // 2·context <= INT64_MAX − 1
}

}  // namespace motion::nn
