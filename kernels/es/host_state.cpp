#include "es/host_state.hpp"

namespace evo::es {

HostState::HostState(const EsConstants& c) {
  const PopulationSizes s = population_sizes(c);
  genes.assign(s.genes, 0.0f);
  parent_slot.assign(2 * s.parents, 0);
  parent_fitness.assign(2 * s.parents, 0.0f);
  plan.assign(3 * s.plan, 0);
  offspring_slot.assign(s.offspring, 0);
  offspring_fitness.assign(s.offspring, 0.0f);
  keys.assign(2 * s.pool, 0);
  entries.assign(2 * s.pool, 0);
  prefix.assign(s.pool, 0);
  counts.assign(s.pool, 0);
  slot_used.assign(s.slots, 0);
  view.genes = genes.data();
  view.parent_slot = parent_slot.data();
  view.next_parent_slot = parent_slot.data() + s.parents;
  view.parent_fitness = parent_fitness.data();
  view.next_parent_fitness = parent_fitness.data() + s.parents;
  view.plan_a = plan.data();
  view.plan_b = plan.data() + s.plan;
  view.plan_cut = plan.data() + 2 * s.plan;
  view.offspring_slot = offspring_slot.data();
  view.offspring_fitness = offspring_fitness.data();
  view.keys = keys.data();
  view.sorted_keys = keys.data() + s.pool;
  view.entries = entries.data();
  view.sorted_entries = entries.data() + s.pool;
  view.prefix = prefix.data();
  view.counts = counts.data();
  view.slot_used = slot_used.data();
  view.champion = &champion;
  view.stats = &stats;
}

}  // namespace evo::es
