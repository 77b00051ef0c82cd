// The CUDA engine against the CPU reference, bit for bit, phase by phase and over 100
// generations; launch shapes that change nothing; device memory admission.
// Skips (reported as skipped by ctest) where no CUDA device is present.
#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "es/breed.hpp"
#include "es/engine.hpp"
#include "es/replace.hpp"
#include "snapshot_compare.hpp"

namespace evo::es {
namespace {

using evo::testing::engine_or_die;
using evo::testing::expect_same_snapshot;

class CudaEngine : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!cuda_device_available()) GTEST_SKIP() << "no CUDA device on this machine";
  }
};

struct Case {
  const char* name;
  v1::JobSpec spec;
};

v1::JobSpec make(const char* task, int length, int mu, int lambda) {
  v1::JobSpec s;
  s.set_task(task);
  s.set_dimensions(length);
  s.mutable_es()->set_population(mu);
  s.mutable_es()->set_offspring(lambda);
  return s;
}

std::vector<Case> cases() {
  std::vector<Case> v;
  v.push_back({"paper_defaults_sphere_30", make("sphere", 30, 100, 100)});
  v.push_back({"rastrigin_7_odd", make("rastrigin", 7, 3, 7)});
  {
    Case c{"ackley_1_rank", make("ackley", 1, 2, 1)};
    c.spec.mutable_es()->set_shaping("rank");
    v.push_back(c);
  }
  {
    Case c{"rosenbrock_255_normal_init", make("rosenbrock", 255, 31, 64)};
    c.spec.set_init("normal");
    v.push_back(c);
  }
  v.push_back({"sphere_256", make("sphere", 256, 17, 17)});
  {
    Case c{"rastrigin_1025_heavy_mutation", make("rastrigin", 1025, 64, 65)};
    c.spec.mutable_es()->set_mutation_rate(0.05f);
    c.spec.mutable_es()->set_mutation_sigma(1.0f);
    v.push_back(c);
  }
  v.push_back({"sphere_65537", make("sphere", 65537, 5, 6)});
  {
    // a rate below 2^-12: the gaps drawn from 32 bits; about three genes fire a generation
    Case c{"tiny_rate_long_genome", make("sphere", 262144, 4, 32)};
    c.spec.mutable_es()->set_mutation_rate(4e-7f);
    v.push_back(c);
  }
  {
    // past the shared-memory pool: the cooperative grid's step
    Case c{"large_pool_rank", make("ackley", 9, 3000, 3001)};
    c.spec.mutable_es()->set_shaping("rank");
    v.push_back(c);
  }
  {
    // the grid's step with more parents than offspring, all ties
    Case c{"grid_pool_ties", make("sphere", 5, 3000, 100)};
    c.spec.mutable_es()->set_mutation_rate(0.0f);
    c.spec.mutable_es()->set_crossover_rate(0.0f);
    v.push_back(c);
  }
  // the most offspring the grid sorts (16 chunks), and fewer parents than its blocks
  v.push_back({"grid_most_chunks", make("rastrigin", 3, 5, 16384)});
  // past what the grid sorts: CUB's device sort, then one block
  v.push_back({"device_sorted_pool", make("rastrigin", 3, 5, 16400)});
  {
    // the largest pool ranked in shared memory (the first ranking sorts 1500 offspring, the later
    // ones 548); copies of parents only, so fitness ties across parents and offspring everywhere
    Case c{"fused_pool_edge_ties", make("sphere", 5, 1500, 548)};
    c.spec.mutable_es()->set_mutation_rate(0.0f);
    c.spec.mutable_es()->set_crossover_rate(0.0f);
    v.push_back(c);
  }
  {
    Case c{"every_gene_mutates_no_elites", make("rastrigin", 33, 40, 40)};
    c.spec.mutable_es()->set_mutation_rate(1.0f);
    c.spec.mutable_es()->set_crossover_rate(1.0f);
    c.spec.mutable_es()->set_elite_fraction(0.0f);
    v.push_back(c);
  }
  return v;
}

// CPU and CUDA engines for one spec, both through generation 0 (null on failure).
std::pair<std::unique_ptr<Engine>, std::unique_ptr<Engine>> started_on_both(const v1::JobSpec& spec) {
  auto cpu = engine_or_die(spec, Backend::kCpu);
  auto gpu = engine_or_die(spec, Backend::kCuda);
  if (!cpu || !gpu || !cpu->start() || !gpu->start()) return {};
  return {std::move(cpu), std::move(gpu)};
}

TEST_F(CudaEngine, EveryPhaseIsBitIdenticalToTheCpuReference) {
  for (const Case& c : cases()) {
    auto [cpu, gpu] = started_on_both(c.spec);
    ASSERT_TRUE(cpu && gpu);
    // start: init, evaluation, replacement, then generation 1's selection and breeding
    expect_same_snapshot(*cpu->snapshot(), *gpu->snapshot(), std::string(c.name) + " after start");
    for (int g = 1; g <= 3; ++g) {
      const std::string at = std::string(c.name) + " generation " + std::to_string(g);
      ASSERT_TRUE(cpu->evaluate().is_ok());
      ASSERT_TRUE(gpu->evaluate().is_ok());
      expect_same_snapshot(*cpu->snapshot(), *gpu->snapshot(), at + " after evaluation");
      ASSERT_TRUE(cpu->tell());
      ASSERT_TRUE(gpu->tell());
      expect_same_snapshot(*cpu->snapshot(), *gpu->snapshot(), at + " after replacement and breeding");
    }
  }
}

TEST_F(CudaEngine, HundredGenerationsAreBitIdenticalToTheCpuReference) {
  for (const Case& c : cases()) {
    auto [cpu, gpu] = started_on_both(c.spec);
    ASSERT_TRUE(cpu && gpu);
    for (int g = 1; g <= 100; ++g) {
      const auto a = cpu->step();
      const auto b = gpu->step();
      ASSERT_TRUE(a && b);
      evo::testing::expect_same_stats(*a, *b, std::string(c.name) + " generation " + std::to_string(g));
      if (g % 10 == 0)
        evo::testing::expect_champion_is_snapshots(*gpu, std::string(c.name) + " generation " + std::to_string(g));
    }
    expect_same_snapshot(*cpu->snapshot(), *gpu->snapshot(), std::string(c.name) + " after 100 generations");
  }
}

// The three ways the CUDA step runs (replace_paths.hpp), and the one a job's step takes on this device.
enum class StepPath { kFused, kGrid, kDeviceSorted };

StepPath step_path(const v1::JobSpec& spec) {
  ReplaceCudaResources r;
  const Status s = prepare_replace_cuda(es_constants(*compile_job(spec)), r);
  EXPECT_TRUE(s.is_ok()) << s.message();
  if (r.fused) return StepPath::kFused;
  return r.grid_blocks > 0 ? StepPath::kGrid : StepPath::kDeviceSorted;
}

// NaN and +-Inf fitness among the parents (the last ones, so that they stay best first) and the
// offspring, or everywhere, on each of the step's paths: the CUDA step ranks them last and weighs
// them as the CPU reference does, bit for bit.
TEST_F(CudaEngine, NonFiniteFitnessStepsAsOnTheCpu) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::pair<Case, StepPath> paths[] = {
      {{"fused", make("sphere", 5, 100, 100)}, StepPath::kFused},
      {{"grid", make("sphere", 5, 3000, 3001)}, StepPath::kGrid},
      {{"grid_most_chunks", make("rastrigin", 3, 5, 16384)}, StepPath::kGrid},
      {{"device_sorted", make("rastrigin", 3, 5, 16400)}, StepPath::kDeviceSorted}};
  for (const auto& [c, path] : paths) {
    ASSERT_EQ(step_path(c.spec), path) << c.name
                                       << ": this device runs the step another way, so the case covers the wrong path";
    for (const bool everywhere : {false, true}) {
      const std::string what = std::string(c.name) + (everywhere ? ", none finite" : ", some non-finite");
      auto source = engine_or_die(c.spec, Backend::kCpu);
      ASSERT_TRUE(source && source->start() && source->evaluate().is_ok());
      Snapshot s = *source->snapshot();
      const std::size_t mu = s.parent_fitness.size();
      for (std::size_t i = everywhere ? 0 : mu - mu / 10 - 1; i < mu; ++i) s.parent_fitness[i] = i % 2 ? nan : -inf;
      for (std::size_t j = 0; j < s.offspring_fitness.size(); ++j) {
        if (everywhere || j % 5 == 0) s.offspring_fitness[j] = j % 3 == 0 ? nan : (j % 3 == 1 ? inf : -inf);
      }
      auto cpu = engine_or_die(c.spec, Backend::kCpu);
      auto gpu = engine_or_die(c.spec, Backend::kCuda);
      ASSERT_TRUE(cpu && gpu);
      ASSERT_TRUE(cpu->restore(s).is_ok());
      ASSERT_TRUE(gpu->restore(s).is_ok());
      for (int g = 1; g <= 3; ++g) {
        const auto a = cpu->tell();
        const auto b = gpu->tell();
        ASSERT_TRUE(a && b);
        evo::testing::expect_same_stats(*a, *b, what + ", generation " + std::to_string(g));
        expect_same_snapshot(*cpu->snapshot(), *gpu->snapshot(), what + ", generation " + std::to_string(g));
        ASSERT_TRUE(cpu->evaluate().is_ok());
        ASSERT_TRUE(gpu->evaluate().is_ok());
      }
    }
  }
}

TEST_F(CudaEngine, LaunchShapesDoNotChangeResults) {
  v1::JobSpec spec = make("rastrigin", 1025, 50, 51);
  spec.mutable_es()->set_mutation_rate(0.05f);
  const LaunchShape shapes[] = {{32, 2}, {64, 1}, {breed_cuda_max_block(), 16}, {256, 4}};
  auto tuned = engine_or_die(spec, Backend::kCuda);
  ASSERT_TRUE(tuned->start());
  for (int g = 0; g < 20; ++g) ASSERT_TRUE(tuned->step());
  const LaunchShape chosen = tuned->launch_shape();
  EXPECT_GT(chosen.breed_block, 0);
  EXPECT_GT(chosen.evaluate_warps, 0);
  for (const LaunchShape& shape : shapes) {
    auto e = engine_or_die(spec, Backend::kCuda, shape);
    ASSERT_TRUE(e->start());
    for (int g = 0; g < 20; ++g) ASSERT_TRUE(e->step());
    expect_same_snapshot(
        *tuned->snapshot(), *e->snapshot(),
        "block " + std::to_string(shape.breed_block) + " warps " + std::to_string(shape.evaluate_warps));
  }
}

// A checkpoint of one backend resumed on the other ends as the uninterrupted CPU run.
TEST_F(CudaEngine, CheckpointsResumeOnTheOtherBackendBitForBit) {
  constexpr int kEnd = 60;
  const evo::testing::TempDir dir;
  Case rank{"rastrigin_7_rank_mu33_lambda9", make("rastrigin", 7, 33, 9)};
  rank.spec.mutable_es()->set_shaping("rank");
  rank.spec.mutable_es()->set_mutation_rate(0.05f);
  const Case minmax{"sphere_255_minmax_mu17_lambda40", make("sphere", 255, 17, 40)};
  for (const Case& c : {rank, minmax}) {
    // the uninterrupted CPU run
    std::vector<GenerationStats> straight;
    auto cpu = engine_or_die(c.spec, Backend::kCpu);
    ASSERT_TRUE(cpu);
    auto stats = cpu->start();
    ASSERT_TRUE(stats);
    straight.push_back(*stats);
    for (int g = 1; g <= kEnd; ++g) {
      stats = cpu->step();
      ASSERT_TRUE(stats);
      straight.push_back(*stats);
    }
    const Snapshot end = *cpu->snapshot();

    for (auto [from, to] : {std::pair{Backend::kCpu, Backend::kCuda}, {Backend::kCuda, Backend::kCpu}}) {
      for (int k : {0, 23}) {
        const std::string what = std::string(c.name) + (from == Backend::kCpu ? " cpu -> cuda" : " cuda -> cpu") +
                                 " at " + std::to_string(k);
        auto first = engine_or_die(c.spec, from);
        ASSERT_TRUE(first && first->start());
        for (int g = 1; g <= k; ++g) ASSERT_TRUE(first->step());
        const Snapshot back = evo::testing::through_checkpoint(
            *first->snapshot(), dir.file(std::string(c.name) + std::to_string(k) + ".ckpt"));
        first.reset();
        auto resumed = engine_or_die(c.spec, to);
        ASSERT_TRUE(resumed);
        const Status restored = resumed->restore(back);
        ASSERT_TRUE(restored.is_ok()) << what << ": " << restored.message();
        expect_same_snapshot(back, *resumed->snapshot(), what + " right after restore");
        for (int g = k + 1; g <= kEnd; ++g) {
          const auto s = resumed->step();
          ASSERT_TRUE(s) << s.status().message();
          evo::testing::expect_same_stats(straight[static_cast<std::size_t>(g)], *s,
                                          what + " generation " + std::to_string(g));
        }
        expect_same_snapshot(end, *resumed->snapshot(), what + " at the end");
      }
    }

    // into a running CUDA engine whose parent arrays seven replacements (start and six
    // generations) left swapped
    auto cpu_at_23 = engine_or_die(c.spec, Backend::kCpu);
    ASSERT_TRUE(cpu_at_23 && cpu_at_23->start());
    for (int g = 1; g <= 23; ++g) ASSERT_TRUE(cpu_at_23->step());
    auto running = engine_or_die(c.spec, Backend::kCuda);
    ASSERT_TRUE(running && running->start());
    for (int g = 1; g <= 6; ++g) ASSERT_TRUE(running->step());
    ASSERT_TRUE(running->restore(*cpu_at_23->snapshot()).is_ok());
    for (int g = 24; g <= kEnd; ++g) {
      const auto s = running->step();
      ASSERT_TRUE(s) << s.status().message();
      evo::testing::expect_same_stats(
          straight[static_cast<std::size_t>(g)], *s,
          std::string(c.name) + " restored over a running engine, generation " + std::to_string(g));
    }
    expect_same_snapshot(end, *running->snapshot(), std::string(c.name) + " restored over a running engine");
  }
}

TEST_F(CudaEngine, RefusesAJobThatDoesNotFitNamingBytesNeededAndFree) {
  v1::JobSpec spec = make("sphere", 1 << 28, 1 << 10, 0);
  spec.set_backend("cuda");
  auto e = make_engine(*compile_job(spec));
  ASSERT_FALSE(e);
  EXPECT_EQ(e.status().code(), StatusCode::kResourceExhausted);
  const std::string& msg = e.status().message();
  EXPECT_NE(msg.find("bytes of device memory"), std::string::npos) << msg;
  EXPECT_NE(msg.find("free of"), std::string::npos) << msg;
}

}  // namespace
}  // namespace evo::es
