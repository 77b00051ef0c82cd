#include "es/population.hpp"

#include <algorithm>
#include <cmath>

namespace evo::es {
namespace {

constexpr double kTwo32 = 4294967296.0;

// The 32-bit threshold of probability p in [0, 1].
std::uint64_t threshold_of(double p) {
  return static_cast<std::uint64_t>(std::llround(std::clamp(p, 0.0, 1.0) * kTwo32));
}

// The thresholds of the two-level mutation (population.hpp) for the rate that
// mutation_threshold stands for, computed once on the host for every backend.
void set_quad_mutation_thresholds(EsConstants& c) {
  const double p = static_cast<double>(c.mutation_threshold) / kTwo32;
  // the chance that some of n genes fires: 1 - (1 - p)^n, accurate for small p
  const auto some_of = [&](int n) { return p >= 1.0 ? 1.0 : -std::expm1(n * std::log1p(-p)); };
  c.quad_mutation_threshold = threshold_of(some_of(4));
  for (int t = 0; t < 4; ++t) {
    // gene t fires given that genes before it did not and some of the 4 - t from it on does;
    // the last one certainly
    c.first_mutation_threshold[t] = p <= 0.0 ? 0 : (t == 3 ? threshold_of(1.0) : threshold_of(p / some_of(4 - t)));
  }
}

}  // namespace

EsConstants es_constants(const JobModel& m) {
  EsConstants c{};
  c.seed = m.seed;
  c.mu = m.mu;
  c.lambda = m.lambda;
  c.length = m.length;
  c.row_stride = m.row_stride;
  c.slots = m.slots;
  c.elite_count = m.elite_count;
  c.lower = m.lower;
  c.upper = m.upper;
  c.init = m.init;
  c.init_mean = m.init_mean;
  c.init_sigma = m.init_sigma;
  c.mutation_sigma = m.mutation_sigma;
  c.crossover_threshold = m.crossover_threshold;
  c.mutation_threshold = m.mutation_threshold;
  c.shaping = m.shaping;
  set_quad_mutation_thresholds(c);
  return c;
}

PopulationSizes population_sizes(const EsConstants& c) {
  PopulationSizes s{};
  s.genes = static_cast<std::uint64_t>(c.slots) * static_cast<std::uint64_t>(c.row_stride);
  s.parents = static_cast<std::uint64_t>(c.mu);
  s.offspring = static_cast<std::uint64_t>(std::max(c.mu, c.lambda));
  s.plan = static_cast<std::uint64_t>(c.lambda);
  s.pool = static_cast<std::uint64_t>(c.mu) + static_cast<std::uint64_t>(c.lambda);
  s.slots = static_cast<std::uint64_t>(c.slots);
  return s;
}

}  // namespace evo::es
