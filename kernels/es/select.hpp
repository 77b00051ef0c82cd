// Fitness shaping and the roulette wheel: host/device functions that selection and
// replacement share on every backend.
//
// The wheel is integer: each entry's shaped fitness becomes a 24-bit fixed-point weight
// and the wheel is the inclusive prefix sum of those weights in 64-bit integers, so any
// scan order gives the same wheel (float prefix sums would depend on the order).
#pragma once

#include <cstdint>

#include "es/population.hpp"
#include "evo/hd.hpp"
#include "evo/rng.hpp"

namespace evo::es {

inline constexpr int kWeightBits = 24;
inline constexpr std::uint32_t kFullWeight = 1u << kWeightBits;
inline constexpr std::uint32_t kNonFiniteKey = 0xFFFFFFFFu;

// A sort key that orders fitness descending, with every non-finite value last.
// Radix-sorting keys ascending (stably) ranks the pool; ties keep entry order.
EVO_HD std::uint32_t descending_key(float f) {
  if (!is_finite(f)) return kNonFiniteKey;
  if (f == 0.0f) f = 0.0f;  // -0 and +0 tie
  const std::uint32_t u = bits_of(f);
  const std::uint32_t ascending = (u & 0x80000000u) ? ~u : (u | 0x80000000u);
  return ~ascending;
}

// The roulette weight of the entry at sorted position p (0 = best) with fitness f, among
// n_finite finite entries whose best and worst are f_best and f_worst. Non-finite
// entries weigh 0; if no entry is finite, every entry weighs 1.
EVO_HD std::uint32_t shaped_weight(Shaping shaping, float f, int p, int n_finite, float f_best, float f_worst) {
  if (n_finite == 0) return 1;
  if (p >= n_finite) return 0;
  if (shaping == Shaping::kRank) return static_cast<std::uint32_t>(n_finite - p);
  if (!(f_best > f_worst)) return kFullWeight;  // all equal: uniform
  const double shaped = (static_cast<double>(f) - static_cast<double>(f_worst)) /
                        (static_cast<double>(f_best) - static_cast<double>(f_worst));
  return static_cast<std::uint32_t>(shaped * static_cast<double>(kFullWeight));
}

// The wheel position that a draw r in [0, total) lands on: the first p with prefix[p] > r.
EVO_HD int roulette_pick(const std::uint64_t* prefix, int n, std::uint64_t r) {
  int lo = 0;
  int hi = n - 1;
  while (lo < hi) {
    const int mid = lo + (hi - lo) / 2;
    if (prefix[mid] > r) {
      hi = mid;
    } else {
      lo = mid + 1;
    }
  }
  return lo;
}

// The d-th roulette draw of generation g's replacement, as a point on a wheel of `total`.
EVO_HD std::uint64_t replacement_draw(const EsConstants& c, std::uint32_t g, int d, std::uint64_t total) {
  const Draw w = philox_draw(c.seed, g, static_cast<std::uint32_t>(d), 0, Purpose::kReplace);
  return uniform_below(w.w[0], w.w[1], total);
}

// Parents (positions in the sorted parent list) and crossover cut of offspring pair p.
struct PairPlan {
  int first, second, cut;
};

// Pair p of generation g: two roulette draws on a wheel of `total`, pick(r) the parent that a
// draw r lands on, then the crossover gate and a cut uniform in [1, L - 1]; without crossover
// cut = L (copies).
template <class Pick>
EVO_HD PairPlan plan_pair(const EsConstants& c, std::uint32_t g, int p, std::uint64_t total, Pick pick) {
  const Draw s = philox_draw(c.seed, g, static_cast<std::uint32_t>(p), 0, Purpose::kSelect);
  const Draw x = philox_draw(c.seed, g, static_cast<std::uint32_t>(p), 0, Purpose::kCrossover);
  PairPlan plan;
  plan.first = pick(uniform_below(s.w[0], s.w[1], total));
  plan.second = pick(uniform_below(s.w[2], s.w[3], total));
  const bool cross = c.length > 1 && x.w[0] < c.crossover_threshold;
  plan.cut = cross ? 1 + static_cast<int>(uniform_below(x.w[1], static_cast<std::uint32_t>(c.length - 1))) : c.length;
  return plan;
}

// The same on the parents' wheel `prefix`.
EVO_HD PairPlan plan_pair(const EsConstants& c, std::uint32_t g, int p, const std::uint64_t* prefix,
                          std::uint64_t total) {
  return plan_pair(c, g, p, total, [&](std::uint64_t r) { return roulette_pick(prefix, c.mu, r); });
}

// Writes pair p's two offspring into the plan: child 2p takes genes [0, cut) from the
// first parent and the rest from the second; child 2p + 1 the other way round.
EVO_HD void write_pair(const EsConstants& c, const PopulationView& v, const PairPlan& plan, int p) {
  const int first = v.parent_slot[plan.first];
  const int second = v.parent_slot[plan.second];
  const int j = 2 * p;
  v.plan_a[j] = first;
  v.plan_b[j] = second;
  v.plan_cut[j] = plan.cut;
  if (j + 1 < c.lambda) {
    v.plan_a[j + 1] = second;
    v.plan_b[j + 1] = first;
    v.plan_cut[j + 1] = plan.cut;
  }
}

}  // namespace evo::es
