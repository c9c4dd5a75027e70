#pragma once
// Fast fixed-point text of doubles for the synthetic corpus writers: the same characters as
// std::to_chars(first, last, v, std::chars_format::fixed, decimals) (correctly rounded
// decimal, "-" kept on negative values that round to zero), about 4x faster. The value is
// scaled by 10^decimals and rounded to an integer; when the scaled value lies too close to a
// rounding tie for the product's own rounding error to be ruled out, when it is too large for
// exact integer arithmetic, or when it is not finite, std::to_chars is used instead.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>

namespace motion::data::synth {

// Appends v with `decimals` (0..9) digits after the point to `out`.
inline void append_fixed(std::string& out, double v, int decimals) {
  static constexpr double kPow[] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9};
  const double x = std::abs(v) * kPow[decimals];
  const double fl = std::floor(x);
  const double frac = x - fl;
  // x carries a relative rounding error below 2^-52 from the product; stay well clear of .5.
  if (!(x < 1e15) || std::abs(frac - 0.5) < 1e-6 * (1.0 + x) * 1e-3 + 1e-9) {
    char buf[400];  // up to 309 integer digits, the point, 9 decimals and the sign
    auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
    out.append(buf, r.ptr);
    return;
  }
  uint64_t n = static_cast<uint64_t>(fl) + (frac > 0.5 ? 1 : 0);
  char buf[40];
  char* p = buf + sizeof buf;
  for (int d = 0; d < decimals; ++d) {
    *--p = static_cast<char>('0' + n % 10);
    n /= 10;
  }
  if (decimals > 0) *--p = '.';
  do {
    *--p = static_cast<char>('0' + n % 10);
    n /= 10;
  } while (n);
  if (std::signbit(v)) *--p = '-';
  out.append(p, buf + sizeof buf);
}

}  // namespace motion::data::synth
