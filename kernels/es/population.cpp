#include "es/population.hpp"

#include <algorithm>

namespace evo::es {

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
  c.mutation_gap_scale = m.mutation_gap_scale;
  c.shaping = m.shaping;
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
