// Confidence bands for the statistical tests (all at about 1 - 1e-3 or tighter).
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

namespace evo::testing {

// The chi-square statistic of observed counts against expected counts.
inline double chi_square(const std::vector<double>& observed, const std::vector<double>& expected) {
  double x = 0.0;
  for (std::size_t i = 0; i < observed.size(); ++i) {
    if (expected[i] > 0.0) x += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
  }
  return x;
}

// The chi-square value exceeded with probability 1e-4 at `df` degrees of freedom
// (Wilson-Hilferty approximation, accurate to a few percent for df >= 3).
inline double chi_square_critical(int df) {
  const double z = 3.719;  // one-sided normal quantile of 1e-4
  const double a = 2.0 / (9.0 * df);
  const double t = 1.0 - a + z * std::sqrt(a);
  return df * t * t * t;
}

// Half-width of a band of k standard deviations around a binomial count's mean.
inline double binomial_band(double n, double p, double k = 4.5) { return k * std::sqrt(n * p * (1.0 - p)); }

}  // namespace evo::testing
