// The CPU engine: determinism, invariants of the state, elitism, resource refusal.
#include "es/engine.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "snapshot_compare.hpp"

namespace evo::es {
namespace {

using evo::testing::engine_or_die;
using evo::testing::expect_same_snapshot;

Snapshot run(const v1::JobSpec& spec, int generations, Backend backend = Backend::kCpu) {
  auto e = engine_or_die(spec, backend);
  EXPECT_TRUE(e->start());
  for (int g = 0; g < generations; ++g) EXPECT_TRUE(e->step());
  return *e->snapshot();
}

TEST(Engine, SameSeedSameStateAtAnyThreadCount) {
  v1::JobSpec spec;
  spec.set_task("rastrigin");
  spec.set_dimensions(37);
  spec.mutable_es()->set_population(21);
  spec.mutable_es()->set_offspring(33);
  spec.mutable_es()->set_mutation_rate(0.05f);
  spec.set_threads(1);
  const Snapshot one = run(spec, 40);
  for (int threads : {2, 3, 8}) {
    spec.set_threads(threads);
    expect_same_snapshot(one, run(spec, 40), std::to_string(threads) + " threads");
  }
  spec.set_seed(2);
  EXPECT_NE(one.parent_genes, run(spec, 40).parent_genes);
}

TEST(Engine, StateInvariantsHoldAtAwkwardSizes) {
  for (int length : {1, 7, 255, 256, 1025, 65537}) {
    for (auto [mu, lambda] : {std::pair{2, 2}, {3, 7}, {7, 1}}) {
      v1::JobSpec spec;
      spec.set_task("ackley");
      spec.set_dimensions(length);
      spec.mutable_es()->set_population(mu);
      spec.mutable_es()->set_offspring(lambda);
      spec.mutable_es()->set_mutation_rate(0.2f);
      auto e = engine_or_die(spec, Backend::kCpu);
      ASSERT_TRUE(e->start());
      float best_seen = -std::numeric_limits<float>::infinity();
      for (int g = 1; g <= 6; ++g) {
        const Snapshot before = *e->snapshot();
        best_seen = std::max(best_seen, *std::max_element(before.parent_fitness.begin(), before.parent_fitness.end()));
        const auto stats = e->step();
        ASSERT_TRUE(stats);
        const Snapshot s = *e->snapshot();
        const std::string at = "L " + std::to_string(length) + " mu " + std::to_string(mu) + " lambda " +
                               std::to_string(lambda) + " gen " + std::to_string(g);
        evo::testing::expect_champion_is_snapshots(*e, at);
        // parents best first, and stats describe them
        EXPECT_TRUE(std::is_sorted(s.parent_fitness.rbegin(), s.parent_fitness.rend())) << at;
        EXPECT_EQ(stats->max, s.parent_fitness.front()) << at;
        EXPECT_EQ(stats->min, s.parent_fitness.back()) << at;
        EXPECT_EQ(stats->generation, g) << at;
        EXPECT_EQ(stats->evaluations, mu + static_cast<std::int64_t>(g) * lambda) << at;
        // the champion is the best ever seen and its row is untouched by the next breeding
        for (float f : s.offspring_fitness) best_seen = std::max(best_seen, f);
        EXPECT_EQ(s.champion.fitness, best_seen) << at;
        const std::set<int> parents(s.parent_slot.begin(), s.parent_slot.end());
        std::set<int> rows;
        for (int row : s.offspring_slot) {
          EXPECT_FALSE(parents.count(row)) << at << ": offspring row " << row << " holds a parent";
          EXPECT_NE(row, s.champion.slot) << at;
          EXPECT_TRUE(rows.insert(row).second) << at << ": two offspring share row " << row;
        }
        for (std::size_t j = 0; j < s.plan_a.size(); ++j) {
          EXPECT_TRUE(parents.count(s.plan_a[j]) && parents.count(s.plan_b[j])) << at;
        }
        for (float x : s.parent_genes) ASSERT_TRUE(x >= -32.768f && x <= 32.768f) << at;
      }
    }
  }
}

TEST(Engine, ElitesOfParentsPlusOffspringSurvive) {
  v1::JobSpec spec;
  spec.set_dimensions(20);
  spec.mutable_es()->set_population(50);
  spec.mutable_es()->set_offspring(70);
  spec.mutable_es()->set_elite_fraction(0.3f);  // 15 elites
  auto e = engine_or_die(spec, Backend::kCpu);
  ASSERT_TRUE(e->start());
  for (int g = 0; g < 30; ++g) {
    ASSERT_TRUE(e->evaluate().is_ok());
    const Snapshot pool = *e->snapshot();
    std::vector<float> all = pool.parent_fitness;
    all.insert(all.end(), pool.offspring_fitness.begin(), pool.offspring_fitness.end());
    std::sort(all.rbegin(), all.rend());
    ASSERT_TRUE(e->tell());
    const Snapshot next = *e->snapshot();
    // every one of the 15 best of the pool is among the new parents (roulette may add copies)
    std::multiset<float> parents(next.parent_fitness.begin(), next.parent_fitness.end());
    for (int i = 0; i < 15; ++i) {
      const auto it = parents.find(all[static_cast<std::size_t>(i)]);
      ASSERT_NE(it, parents.end()) << "generation " << g << ": elite " << i << " (" << all[static_cast<std::size_t>(i)]
                                   << ") was lost";
      parents.erase(it);
    }
  }
}

TEST(Engine, RefusesAJobThatDoesNotFitNamingTheBytes) {
  v1::JobSpec spec;
  spec.set_dimensions(1 << 28);
  spec.mutable_es()->set_population(1 << 20);
  auto e = make_engine(*compile_job(spec));
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(e.status().message().find("bytes"), std::string::npos) << e.status().message();
  EXPECT_NE(e.status().message().find("2251800887427072"), std::string::npos)  // (2^21 + 1) x 2^28 x 4
      << e.status().message();
}

TEST(Engine, CudaBackendIsRefusedClearlyWithoutACudaDevice) {
  if (cuda_device_available()) GTEST_SKIP() << "a CUDA device is present";
  v1::JobSpec spec;
  spec.set_backend("cuda");
  auto e = make_engine(*compile_job(spec));
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(e.status().message().find("backend = \"cuda\""), std::string::npos) << e.status().message();
}

}  // namespace
}  // namespace evo::es
