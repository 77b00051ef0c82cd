#include "evo/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "stat_bands.hpp"

namespace evo {
namespace {

TEST(Rng, PhiloxMatchesRandom123KnownAnswer) {
  // Random123's kat_vectors: philox4x32 10 rounds, counter 0 and key 0
  using Rng = r123::Philox4x32;
  const Rng::ctr_type out = Rng()(Rng::ctr_type{{0, 0, 0, 0}}, Rng::key_type{{0, 0}});
  EXPECT_EQ(out.v[0], 0x6627e8d5u);
  EXPECT_EQ(out.v[1], 0xe169c58du);
  EXPECT_EQ(out.v[2], 0xbc57ac4cu);
  EXPECT_EQ(out.v[3], 0x9b00dbd8u);
}

TEST(Rng, DrawsDependOnEveryCounterWordAndTheSeed) {
  const Draw base = philox_draw(7, 1, 2, 3, Purpose::kSelect);
  const Draw others[] = {philox_draw(8, 1, 2, 3, Purpose::kSelect),    philox_draw(7, 2, 2, 3, Purpose::kSelect),
                         philox_draw(7, 1, 3, 3, Purpose::kSelect),    philox_draw(7, 1, 2, 4, Purpose::kSelect),
                         philox_draw(7, 1, 2, 3, Purpose::kCrossover), philox_draw(7, 1, 2, 3, Purpose::kSelect, 1)};
  for (const Draw& d : others) EXPECT_NE(base.w[0], d.w[0]);
}

TEST(Rng, UniformBelowIsUniform) {
  constexpr int kBins = 37;
  constexpr int kDraws = 200000;
  std::vector<double> seen(kBins, 0.0);
  for (int i = 0; i < kDraws; ++i) {
    const Draw d = philox_draw(11, 0, static_cast<std::uint32_t>(i), 0, Purpose::kSelect);
    const auto k = uniform_below(d.w[0], d.w[1], kBins);
    ASSERT_LT(k, static_cast<std::uint64_t>(kBins));
    seen[k] += 1.0;
  }
  const std::vector<double> want(kBins, static_cast<double>(kDraws) / kBins);
  EXPECT_LT(testing::chi_square(seen, want), testing::chi_square_critical(kBins - 1));
}

TEST(Rng, NormalDrawHasTheMomentsOfAStandardNormal) {
  constexpr int kDraws = 400000;
  double sum = 0.0, sq = 0.0, fourth = 0.0;
  int beyond_2 = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double z = normal_draw(3, 1, static_cast<std::uint32_t>(i), 5, Purpose::kMutateNormal);
    sum += z;
    sq += z * z;
    fourth += z * z * z * z;
    beyond_2 += std::fabs(z) > 2.0;
  }
  const double n = kDraws;
  EXPECT_NEAR(sum / n, 0.0, 4.5 / std::sqrt(n));            // sd of the mean: 1 / sqrt(n)
  EXPECT_NEAR(sq / n, 1.0, 4.5 * std::sqrt(2.0 / n));       // sd of the variance: sqrt(2 / n)
  EXPECT_NEAR(fourth / n, 3.0, 4.5 * std::sqrt(96.0 / n));  // sd of the 4th moment: sqrt(96 / n)
  const double p2 = 0.04550026;                             // P(|Z| > 2)
  EXPECT_NEAR(beyond_2, n * p2, testing::binomial_band(n, p2));
}

}  // namespace
}  // namespace evo
