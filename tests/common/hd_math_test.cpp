// Our transcendental functions against libm: close in value (they need not match its bits).
#include "evo/hd_math.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace evo {
namespace {

double rel_err(double got, double want) { return std::fabs(got - want) / std::fmax(std::fabs(want), 1e-300); }

TEST(HdMath, FloatLogMatchesLibmOnTheUnitInterval) {
  for (float x = 1e-30f; x <= 1.0f; x *= 1.0007f) {
    const float want = std::log(x);
    EXPECT_LE(std::fabs(hd_logf(x) - want), 2.0f * std::fabs(std::nextafter(want, 0.0f) - want) + 1e-7f) << x;
  }
  EXPECT_EQ(hd_logf(1.0f), 0.0f);
}

// ln(1 - v) keeps its relative precision down to the smallest v of a 32-bit grid, where
// hd_logf(1 - v) would round v away.
TEST(HdMath, LogOneMinusMatchesLibmDownToTinyArguments) {
  for (float v = 0x1p-32f; v < 1.0f; v *= 1.0007f) {
    const double want = std::log1p(-static_cast<double>(v));
    EXPECT_LT(rel_err(hd_log1mf(v), want), 4e-7) << v;
  }
  EXPECT_EQ(hd_log1mf(0.0f), 0.0f);
}

TEST(HdMath, ExpMatchesLibm) {
  for (double x = -700.0; x < 700.0; x += 0.731) EXPECT_LT(rel_err(hd_exp(x), std::exp(x)), 1e-15) << x;
  EXPECT_EQ(hd_exp(0.0), 1.0);
  EXPECT_EQ(hd_exp(-800.0), 0.0);
  EXPECT_TRUE(std::isinf(hd_exp(800.0)));
}

TEST(HdMath, CosTwoPiMatchesLibmAndIsExactlyPeriodic) {
  for (int i = -50000; i < 50000; i += 7) {
    const double x = i * 0x1p-10;                                            // dyadic, so x + 1024 is exact
    EXPECT_LT(std::fabs(hd_cos_2pi(x) - std::cos(kTwoPi * x)), 2e-13) << x;  // libm's own 2*pi*x rounding dominates
    EXPECT_EQ(hd_cos_2pi(x), hd_cos_2pi(x + 1024.0)) << x;
  }
  for (double x = -50.0; x < 50.0; x += 0.0013) EXPECT_LT(std::fabs(hd_cos_2pi(x) - std::cos(kTwoPi * x)), 2e-13) << x;
  EXPECT_EQ(hd_cos_2pi(0.0), 1.0);
  EXPECT_EQ(hd_cos_2pi(0.5), -1.0);
  EXPECT_EQ(hd_cos_2pi(3.0), 1.0);
  EXPECT_LT(std::fabs(hd_cos_2pi(0.25)), 1e-16);
}

}  // namespace
}  // namespace evo
