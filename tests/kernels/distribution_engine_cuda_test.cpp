// The distribution strategies' CUDA engine against their CPU reference, bit for bit after every one of 100
// generations at awkward sizes; evaluators that read host or device memory and return non-finite fitness;
// launch shapes that change nothing; checkpoints resumed on the other backend; device memory admission.
// Skips (reported as skipped by ctest) where no CUDA device is present.
#include <cuda_runtime.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "es/engine.hpp"
#include "snapshot_compare.hpp"
#include "tasks/analytic.hpp"

namespace evo::es {
namespace {

using evo::testing::compile_or_die;
using evo::testing::engine_or_die;
using evo::testing::expect_same_snapshot;
using evo::testing::expect_same_stats;

class CudaDistribution : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!cuda_device_available()) GTEST_SKIP() << "no CUDA device on this machine";
  }
};

constexpr const char* kStrategies[] = {"openai-es", "pgpe"};

v1::JobSpec make(const char* task, const char* strategy, int length, int pairs) {
  v1::JobSpec s;
  s.set_task(task);
  s.set_dimensions(length);
  s.mutable_es()->set_strategy(strategy);
  s.mutable_es()->set_population(2 * pairs);
  return s;
}

std::string name_of(const v1::JobSpec& s) {
  return s.es().strategy() + " " + s.task() + " L " + std::to_string(s.dimensions()) + " pairs " +
         std::to_string(s.es().population() / 2);
}

// Steps both engines `generations` times from where they are, expecting the same statistics and state after
// every generation.
void expect_same_run(Engine& cpu, Engine& gpu, int generations, const std::string& what) {
  for (int g = 1; g <= generations; ++g) {
    const auto a = cpu.step();
    const auto b = gpu.step();
    ASSERT_TRUE(a) << a.status().message();
    ASSERT_TRUE(b) << b.status().message();
    const std::string at = what + " generation " + std::to_string(a->generation);
    expect_same_stats(*a, *b, at);
    expect_same_snapshot(*cpu.snapshot(), *gpu.snapshot(), at);
    evo::testing::expect_champion_is_snapshots(gpu, at);
    if (::testing::Test::HasFailure()) return;  // one generation's report is enough
  }
}

TEST_F(CudaDistribution, HundredGenerationsAreBitIdenticalToTheCpuReference) {
  const char* tasks[] = {"sphere", "rastrigin", "ackley", "rosenbrock"};
  int t = 0;
  for (const char* strategy : kStrategies) {
    for (int length : {1, 7, 255, 1025, 9000}) {  // 9000: three chunks of the sums of squares
      for (int pairs : {1, 3, 64}) {
        v1::JobSpec spec = make(tasks[t++ % 4], strategy, length, pairs);
        if (std::string(strategy) == "openai-es") spec.mutable_es()->mutable_openai()->set_sigma(0.5f);
        auto cpu = engine_or_die(spec, Backend::kCpu);
        auto gpu = engine_or_die(spec, Backend::kCuda);
        ASSERT_TRUE(cpu && gpu);
        const auto a = cpu->start();
        const auto b = gpu->start();
        ASSERT_TRUE(a && b);
        expect_same_stats(*a, *b, name_of(spec) + " start");
        expect_same_snapshot(*cpu->snapshot(), *gpu->snapshot(), name_of(spec) + " start");
        expect_same_run(*cpu, *gpu, 100, name_of(spec));
        ASSERT_FALSE(HasFailure()) << name_of(spec);
      }
    }
  }
}

// The sphere, with NaN for every third row and +-inf for every fifth, reading the genomes where the engine
// says: host memory, or (copying them here first) device memory.
class PoisonedSphere final : public TaskEvaluator {
 public:
  explicit PoisonedSphere(bool device) : device_(device) {}
  bool reads_device_genomes() const override { return device_; }
  Status evaluate(std::int64_t, const tasks::GenomeBatch& batch, float* fitness) override {
    tasks::GenomeBatch host = batch;
    if (device_) {
      int rows_end = 0;
      std::vector<std::int32_t> rows(static_cast<std::size_t>(batch.count));
      if (cudaMemcpy(rows.data(), batch.rows, rows.size() * sizeof(std::int32_t), cudaMemcpyDeviceToHost) !=
          cudaSuccess) {
        return internal_error("rows copy");
      }
      for (std::int32_t r : rows) rows_end = std::max(rows_end, r + 1);
      genes_.resize(static_cast<std::size_t>(rows_end) * batch.row_stride);
      if (cudaMemcpy(genes_.data(), batch.genes, genes_.size() * sizeof(float), cudaMemcpyDeviceToHost) !=
          cudaSuccess) {
        return internal_error("genes copy");
      }
      rows_ = std::move(rows);
      host.genes = genes_.data();
      host.rows = rows_.data();
    }
    tasks::evaluate_analytic_ref(AnalyticFunction::kSphere, host, fitness, one_thread_);
    for (int i = 0; i < batch.count; ++i) {
      if (i % 3 == 0) fitness[i] = std::numeric_limits<float>::quiet_NaN();
      if (i % 5 == 4) fitness[i] = (i % 2 ? 1.0f : -1.0f) * std::numeric_limits<float>::infinity();
    }
    return Status::ok();
  }

 private:
  bool device_;
  ThreadPool one_thread_{1};
  std::vector<float> genes_;
  std::vector<std::int32_t> rows_;
};

TEST_F(CudaDistribution, EvaluatorsOnHostOrDeviceMemoryWithNonFiniteFitnessRunAsOnTheCpu) {
  for (const char* strategy : kStrategies) {
    for (const bool device : {false, true}) {
      const v1::JobSpec spec = make("sphere", strategy, 37, 10);
      const JobModel m = compile_or_die(spec);
      PoisonedSphere on_host(false);
      PoisonedSphere evaluator(device);
      auto cpu = make_cpu_engine(m, &on_host);
      auto gpu = make_cuda_engine(m, {}, &evaluator);
      ASSERT_TRUE(cpu && gpu) << (cpu ? gpu.status().message() : cpu.status().message());
      const std::string what = std::string(strategy) + (device ? ", device genomes" : ", host genomes");
      const auto a = (*cpu)->start();
      const auto b = (*gpu)->start();
      ASSERT_TRUE(a && b);
      expect_same_stats(*a, *b, what + " start");
      expect_same_run(**cpu, **gpu, 30, what);
    }
  }
}

TEST_F(CudaDistribution, LaunchShapesDoNotChangeResults) {
  for (const char* strategy : kStrategies) {
    const v1::JobSpec spec = make("rastrigin", strategy, 300, 40);
    auto tuned = engine_or_die(spec, Backend::kCuda);
    ASSERT_TRUE(tuned->start());
    for (int g = 0; g < 20; ++g) ASSERT_TRUE(tuned->step());
    EXPECT_GT(tuned->launch_shape().evaluate_warps, 0);
    for (int warps : {1, 4, 16}) {
      auto e = engine_or_die(spec, Backend::kCuda, {0, warps});
      ASSERT_TRUE(e->start());
      for (int g = 0; g < 20; ++g) ASSERT_TRUE(e->step());
      expect_same_snapshot(*tuned->snapshot(), *e->snapshot(), std::string(strategy) + " " + std::to_string(warps));
    }
  }
}

// A checkpoint of one backend resumed on the other, and a CPU state restored over a running CUDA engine, end
// as the uninterrupted CPU run.
TEST_F(CudaDistribution, CheckpointsResumeOnTheOtherBackendBitForBit) {
  constexpr int kEnd = 60;
  const evo::testing::TempDir dir;
  for (const char* strategy : kStrategies) {
    const v1::JobSpec spec = make("rastrigin", strategy, 255, 7);
    std::vector<GenerationStats> straight;
    auto cpu = engine_or_die(spec, Backend::kCpu);
    auto stats = cpu->start();
    ASSERT_TRUE(stats);
    straight.push_back(*stats);
    std::vector<Snapshot> states{*cpu->snapshot()};
    for (int g = 1; g <= kEnd; ++g) {
      stats = cpu->step();
      ASSERT_TRUE(stats);
      straight.push_back(*stats);
      states.push_back(*cpu->snapshot());
    }
    for (auto [from, to] : {std::pair{Backend::kCpu, Backend::kCuda}, {Backend::kCuda, Backend::kCpu}}) {
      for (int k : {0, 23}) {
        const std::string what = std::string(strategy) + (from == Backend::kCpu ? " cpu -> cuda" : " cuda -> cpu") +
                                 " at " + std::to_string(k);
        auto first = engine_or_die(spec, from);
        ASSERT_TRUE(first && first->start());
        for (int g = 1; g <= k; ++g) ASSERT_TRUE(first->step());
        const Snapshot back = evo::testing::through_checkpoint(*first->snapshot(), dir.file("job.ckpt"));
        first.reset();
        auto resumed = engine_or_die(spec, to);
        ASSERT_TRUE(resumed);
        const Status restored = resumed->restore(back);
        ASSERT_TRUE(restored.is_ok()) << what << ": " << restored.message();
        expect_same_snapshot(states[static_cast<std::size_t>(k)], *resumed->snapshot(), what + " right after restore");
        for (int g = k + 1; g <= kEnd; ++g) {
          const auto s = resumed->step();
          ASSERT_TRUE(s) << s.status().message();
          expect_same_stats(straight[static_cast<std::size_t>(g)], *s, what + " generation " + std::to_string(g));
        }
        expect_same_snapshot(states.back(), *resumed->snapshot(), what + " at the end");
      }
    }
    auto running = engine_or_die(spec, Backend::kCuda);
    ASSERT_TRUE(running && running->start());
    for (int g = 1; g <= 6; ++g) ASSERT_TRUE(running->step());
    ASSERT_TRUE(running->restore(states[23]).is_ok());
    for (int g = 24; g <= kEnd; ++g) ASSERT_TRUE(running->step());
    expect_same_snapshot(states.back(), *running->snapshot(),
                         std::string(strategy) + " restored over a running engine");
  }
}

TEST_F(CudaDistribution, RefusesAJobThatDoesNotFitNamingBytesNeededAndFree) {
  v1::JobSpec spec = make("sphere", "pgpe", 1 << 28, 1 << 9);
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
