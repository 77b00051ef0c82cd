#include "evo/analytic.hpp"

namespace evo {

std::optional<AnalyticFunction> analytic_function_from_name(std::string_view name) {
  if (name == "sphere") return AnalyticFunction::kSphere;
  if (name == "rastrigin") return AnalyticFunction::kRastrigin;
  if (name == "rosenbrock") return AnalyticFunction::kRosenbrock;
  if (name == "ackley") return AnalyticFunction::kAckley;
  return std::nullopt;
}

const char* analytic_function_name(AnalyticFunction f) {
  switch (f) {
    case AnalyticFunction::kSphere:
      return "sphere";
    case AnalyticFunction::kRastrigin:
      return "rastrigin";
    case AnalyticFunction::kRosenbrock:
      return "rosenbrock";
    case AnalyticFunction::kAckley:
      return "ackley";
  }
  return "unknown";
}

double analytic_default_bound(AnalyticFunction f) {
  switch (f) {
    case AnalyticFunction::kSphere:
    case AnalyticFunction::kRastrigin:
      return 5.12;
    case AnalyticFunction::kRosenbrock:
      return 2.048;
    case AnalyticFunction::kAckley:
      return 32.768;
  }
  return 1.0;
}

}  // namespace evo
