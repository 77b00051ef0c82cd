// The analytic benchmark functions, as per-gene terms shared by every backend.
//
// Each function is minimised by its textbook definition; evo maximises, so fitness is
// the negated value. Terms are computed in double and summed in a fixed order (see
// lane_sum.hpp) so that CPU and GPU produce the same bits.
#pragma once

#include <optional>
#include <string_view>

#include "evo/hd.hpp"
#include "evo/hd_math.hpp"

namespace evo {

enum class AnalyticFunction { kSphere, kRastrigin, kRosenbrock, kAckley };

// The function named `name` (sphere, rastrigin, rosenbrock, ackley), if there is one.
std::optional<AnalyticFunction> analytic_function_from_name(std::string_view name);

// The lower-case name of a function.
const char* analytic_function_name(AnalyticFunction f);

// The customary search box [-bound, bound] of each function.
double analytic_default_bound(AnalyticFunction f);

// The term of gene k in the function's main sum; `next` is gene k + 1 (Rosenbrock only),
// `has_next` says whether it exists.
EVO_HD double analytic_term(AnalyticFunction f, double x, double next, bool has_next) {
  switch (f) {
    case AnalyticFunction::kSphere:
    case AnalyticFunction::kAckley:  // Ackley's first sum is also sum x^2
      return x * x;
    case AnalyticFunction::kRastrigin:
      return x * x - 10.0 * hd_cos_2pi(x);
    case AnalyticFunction::kRosenbrock: {
      if (!has_next) return 0.0;
      const double a = next - x * x;
      const double b = 1.0 - x;
      return 100.0 * a * a + b * b;
    }
  }
  return 0.0;
}

// Ackley's second sum: cos(2 pi x); zero for the other functions.
EVO_HD double analytic_second_term(AnalyticFunction f, double x) {
  return f == AnalyticFunction::kAckley ? hd_cos_2pi(x) : 0.0;
}

// The fitness (negated function value) from the two sums over n genes.
EVO_HD float analytic_fitness(AnalyticFunction f, double sum, double second_sum, int n) {
  double value = sum;
  if (f == AnalyticFunction::kRastrigin) value = 10.0 * n + sum;
  if (f == AnalyticFunction::kAckley) {
    const double dn = static_cast<double>(n);
    value = -20.0 * hd_exp(-0.2 * sqrt(sum / dn)) - hd_exp(second_sum / dn) + 20.0 + kE;
  }
  return static_cast<float>(-value);
}

}  // namespace evo
