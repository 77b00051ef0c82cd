// CPU reference of replacement, statistics and next selection.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

#include "es/replace.hpp"
#include "es/select.hpp"
#include "es/stats.hpp"

namespace evo::es {

ReplaceArgs replace_args(const EsConstants& c, std::uint32_t g) {
  if (g == 0) return {0, c.mu, c.mu, 0};
  return {c.mu, c.lambda, c.elite_count, g};
}

void replace_ref(const EsConstants& c, PopulationView& v, const ReplaceArgs& a) {
  const int n = a.parents_in + a.offspring_in;

  // rank
  for (int e = 0; e < n; ++e) {
    v.keys[e] = descending_key(pool_fitness(v, a, e));
    v.entries[e] = e;
  }
  std::copy(v.entries, v.entries + n, v.sorted_entries);
  std::stable_sort(v.sorted_entries, v.sorted_entries + n, [&](int x, int y) { return v.keys[x] < v.keys[y]; });
  for (int p = 0; p < n; ++p) v.sorted_keys[p] = v.keys[v.sorted_entries[p]];
  const int n_finite =
      static_cast<int>(std::lower_bound(v.sorted_keys, v.sorted_keys + n, kNonFiniteKey) - v.sorted_keys);

  // wheel over the pool
  const float f_best = pool_fitness(v, a, v.sorted_entries[0]);
  const float f_worst = n_finite > 0 ? pool_fitness(v, a, v.sorted_entries[n_finite - 1]) : f_best;
  std::uint64_t total = 0;
  for (int p = 0; p < n; ++p) {
    total += shaped_weight(c.shaping, pool_fitness(v, a, v.sorted_entries[p]), p, n_finite, f_best, f_worst);
    v.prefix[p] = total;
  }

  // elitism, then roulette
  for (int p = 0; p < n; ++p) v.counts[p] = p < a.elites ? 1 : 0;
  for (int d = 0; d < c.mu - a.elites; ++d) {
    ++v.counts[roulette_pick(v.prefix, n, replacement_draw(c, a.generation, d, total))];
  }

  // survivors in rank order
  int out = 0;
  for (int p = 0; p < n; ++p) {
    for (int t = 0; t < v.counts[p]; ++t, ++out) {
      v.next_parent_slot[out] = pool_slot(v, a, v.sorted_entries[p]);
      v.next_parent_fitness[out] = pool_fitness(v, a, v.sorted_entries[p]);
    }
  }
  std::swap(v.parent_slot, v.next_parent_slot);
  std::swap(v.parent_fitness, v.next_parent_fitness);

  // champion and statistics
  if (n_finite > 0 && improves_champion(*v.champion, f_best)) {
    *v.champion = {pool_slot(v, a, v.sorted_entries[0]), f_best, static_cast<std::int64_t>(a.generation)};
  }
  const int parents_finite =
      static_cast<int>(std::find_if(v.parent_fitness, v.parent_fitness + c.mu, [](float f) { return !is_finite(f); }) -
                       v.parent_fitness);
  const double mean =
      lane_sum_host(parents_finite, [&](int i) { return static_cast<double>(v.parent_fitness[i]); }) / parents_finite;
  const double sq = lane_sum_host(parents_finite, [&](int i) {
    const double d = static_cast<double>(v.parent_fitness[i]) - mean;
    return d * d;
  });
  *v.stats = make_stats(a, *v.stats, v.parent_fitness, parents_finite, mean, sq, v.sorted_entries[0], *v.champion);

  // rows for the next offspring
  std::fill(v.slot_used, v.slot_used + c.slots, 0);
  for (int i = 0; i < c.mu; ++i) v.slot_used[v.parent_slot[i]] = 1;
  if (v.champion->slot >= 0) v.slot_used[v.champion->slot] = 1;
  for (int s = 0, j = 0; s < c.slots && j < c.lambda; ++s) {
    if (!v.slot_used[s]) v.offspring_slot[j++] = s;
  }

  // next selection: the parents' wheel, then the pairs
  const float p_best = v.parent_fitness[0];
  const float p_worst = parents_finite > 0 ? v.parent_fitness[parents_finite - 1] : p_best;
  std::uint64_t parent_total = 0;
  for (int i = 0; i < c.mu; ++i) {
    parent_total += shaped_weight(c.shaping, v.parent_fitness[i], i, parents_finite, p_best, p_worst);
    v.prefix[i] = parent_total;
  }
  for (int p = 0; 2 * p < c.lambda; ++p) write_pair(c, v, plan_pair(c, a.generation + 1, p, v.prefix, parent_total), p);
}

}  // namespace evo::es
