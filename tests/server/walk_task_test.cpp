// The walk task through the ES engine: evolution walks further, and the run does not
// depend on how many physics threads evaluate it.
#include "sim/walk_task.hpp"

#include <gtest/gtest.h>

#include <cstring>

namespace evo::sim {
namespace {

struct Outcome {
  float initial_best;
  float final_best;
  es::Snapshot last;
};

Outcome evolve(int threads, int generations) {
  JobSpec spec;
  spec.task = "walk";
  spec.walk.hidden = 8;
  spec.walk.seconds = 2.0f;
  spec.es.population = 20;
  spec.generations = generations;
  spec.backend = Backend::kCpu;
  spec.threads = threads;
  const auto model = compile_job(spec);
  EXPECT_TRUE(model) << model.status().message();
  auto walk = WalkEvaluator::create(*model, threads);
  EXPECT_TRUE(walk) << walk.status().message();
  auto engine = es::make_engine(*model, {}, walk->get());
  EXPECT_TRUE(engine) << engine.status().message();
  Outcome o{};
  auto stats = (*engine)->start();
  o.initial_best = stats->best_ever;
  for (int g = 0; g < generations; ++g) stats = (*engine)->step();
  o.final_best = stats->best_ever;
  o.last = *(*engine)->snapshot();
  EXPECT_EQ((*walk)->totals().episodes, 20 + 20 * generations);
  return o;
}

TEST(WalkTask, EvolutionWalksFurther) {
  // measured 2026-12-13: 1.29 m at generation 0, 1.77 m after 10 generations
  const Outcome o = evolve(2, 10);
  EXPECT_GT(o.initial_best, 0.0f);
  EXPECT_GT(o.final_best, o.initial_best + 0.2f) << "initial " << o.initial_best << " final " << o.final_best;
}

TEST(WalkTask, ThreadCountChangesNothing) {
  const Outcome one = evolve(1, 4);
  const Outcome three = evolve(3, 4);
  ASSERT_EQ(one.last.parent_fitness.size(), three.last.parent_fitness.size());
  EXPECT_EQ(std::memcmp(one.last.parent_fitness.data(), three.last.parent_fitness.data(),
                        one.last.parent_fitness.size() * sizeof(float)),
            0);
  ASSERT_EQ(one.last.champion_genes.size(), three.last.champion_genes.size());
  EXPECT_EQ(std::memcmp(one.last.champion_genes.data(), three.last.champion_genes.data(),
                        one.last.champion_genes.size() * sizeof(float)),
            0);
}

TEST(WalkTask, TheCudaBackendIsRefusedClearly) {
  JobSpec spec;
  spec.task = "walk";
  spec.backend = Backend::kCuda;
  const auto model = compile_job(spec);
  ASSERT_TRUE(model);
  auto walk = WalkEvaluator::create(*model, 1);
  ASSERT_TRUE(walk);
  const auto engine = es::make_engine(*model, {}, walk->get());
  ASSERT_FALSE(engine);
  EXPECT_EQ(engine.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(engine.status().message().find("task = \"walk\""), std::string::npos) << engine.status().message();
}

}  // namespace
}  // namespace evo::sim
