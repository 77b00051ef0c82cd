// The few transcendental functions evo needs, written from + - * / and sqrt only.
//
// libm and CUDA's math library disagree in the last bit; these agree because every
// operation is IEEE-rounded the same way on both (build with nvcc --fmad=false and
// g++ -ffp-contract=off, as the CMake files do). Accuracy: a few ulp of double.
#pragma once

#include <cstdint>

#include "evo/hd.hpp"

namespace evo {

inline constexpr double kLn2Hi = 6.93147180369123816490e-01;  // ln 2, high bits
inline constexpr double kLn2Lo = 1.90821492927058770002e-10;  // ln 2 - kLn2Hi
inline constexpr double kTwoPi = 6.28318530717958647692;
inline constexpr double kE = 2.71828182845904523536;
inline constexpr std::uint64_t kPosInfBits = 0x7FF0000000000000ull;
inline constexpr std::uint64_t kNanBits = 0x7FF8000000000000ull;

// 2 atanh(t) = ln((1 + t) / (1 - t)) in float for |t| < 0.172: odd series to t^9
// (|t|^11 / 11 < 4e-10).
EVO_HD float two_atanhf(float t) {
  const float t2 = t * t;
  float p = 1.0f / 9.0f;
  p = p * t2 + 1.0f / 7.0f;
  p = p * t2 + 1.0f / 5.0f;
  p = p * t2 + 1.0f / 3.0f;
  return 2.0f * t + 2.0f * t * t2 * p;
}

// Natural logarithm in float for normal x in (0, 1] (the polar method's argument);
// within 2 ulp of float. Float is all the polar method needs.
EVO_HD float hd_logf(float x) {
  std::uint32_t u = bits_of(x);
  int e = static_cast<int>((u >> 23) & 0xFF) - 127;
  u = (u & 0x007FFFFFu) | 0x3F800000u;
  float m;
  memcpy(&m, &u, sizeof m);
  if (m > 1.41421356f) {
    m = m * 0.5f;
    e += 1;
  }
  const float log_m = two_atanhf((m - 1.0f) / (m + 1.0f));  // |t| < 0.172
  const float fe = static_cast<float>(e);
  return fe * 0.693145752f + (log_m + fe * 1.42860677e-06f);  // ln 2 split so fe * hi is exact
}

// ln(1 - v) in float for v in [0, 1), to float's relative precision even for tiny v, where
// hd_logf(1 - v) would lose v to the rounding of 1 - v: 2 atanh(-v / (2 - v)) below 0.25.
EVO_HD float hd_log1mf(float v) {
  return v < 0.25f ? two_atanhf(-v / (2.0f - v)) : hd_logf(1.0f - v);  // |t| <= 1/7 below 0.25
}

// e^x; 0 below -745, +inf above 709.78.
EVO_HD double hd_exp(double x) {
  if (x != x) return x;
  if (x > 709.78) return double_from_bits(kPosInfBits);
  if (x < -745.0) return 0.0;
  // x = k ln2 + r, |r| <= ln2 / 2
  const double kf = x * 1.4426950408889634 + (x < 0.0 ? -0.5 : 0.5);
  const int k = static_cast<int>(kf);
  const double dk = static_cast<double>(k);
  const double r = (x - dk * kLn2Hi) - dk * kLn2Lo;
  // Taylor series to r^14 (|r|^15 / 15! < 4e-21)
  double p = 1.0 / 87178291200.0;
  p = p * r + 1.0 / 6227020800.0;
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  // scale by 2^k in two steps so that subnormal results stay right
  const int k1 = k / 2;
  const int k2 = k - k1;
  const double s1 = double_from_bits(static_cast<std::uint64_t>(k1 + 1023) << 52);
  const double s2 = double_from_bits(static_cast<std::uint64_t>(k2 + 1023) << 52);
  return p * s1 * s2;
}

// cos(theta) and sin(theta) for |theta| <= pi / 4, by Taylor series.
EVO_HD double cos_small(double theta) {
  const double t2 = theta * theta;
  double p = 1.0 / 20922789888000.0;  // 1/16!
  p = -p * t2 + 1.0 / 87178291200.0;  // 1/14!
  p = -p * t2 + 1.0 / 479001600.0;
  p = -p * t2 + 1.0 / 3628800.0;
  p = -p * t2 + 1.0 / 40320.0;
  p = -p * t2 + 1.0 / 720.0;
  p = -p * t2 + 1.0 / 24.0;
  p = -p * t2 + 0.5;
  return 1.0 - p * t2;
}
EVO_HD double sin_small(double theta) {
  const double t2 = theta * theta;
  double p = 1.0 / 355687428096000.0;   // 1/17!
  p = -p * t2 + 1.0 / 1307674368000.0;  // 1/15!
  p = -p * t2 + 1.0 / 6227020800.0;
  p = -p * t2 + 1.0 / 39916800.0;
  p = -p * t2 + 1.0 / 362880.0;
  p = -p * t2 + 1.0 / 5040.0;
  p = -p * t2 + 1.0 / 120.0;
  p = -p * t2 + 1.0 / 6.0;
  return theta - theta * t2 * p;
}

// cos(2 pi x), with the argument reduced exactly (the period is 1 in x).
EVO_HD double hd_cos_2pi(double x) {
  if (!(x - x == 0.0)) return double_from_bits(kNanBits);  // NaN or infinite
  // y = x - nearest integer, exact for |x| < 2^52; larger doubles are integers
  double y = 0.0;
  if (x < 4503599627370496.0 && x > -4503599627370496.0) {
    const double shifter = 6755399441055744.0;  // 1.5 * 2^52
    const double n = (x + shifter) - shifter;
    y = x - n;
  }
  double a = y < 0.0 ? -y : y;  // [0, 1/2]
  double sign = 1.0;
  if (a > 0.25) {  // cos(2 pi a) = -cos(2 pi (1/2 - a))
    a = 0.5 - a;
    sign = -1.0;
  }
  if (a > 0.125) return sign * sin_small(kTwoPi * (0.25 - a));  // cos = sin of the complement
  return sign * cos_small(kTwoPi * a);
}

}  // namespace evo
