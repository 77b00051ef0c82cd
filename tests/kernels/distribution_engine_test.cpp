// The distribution strategies' CPU engine: one update against the formulas of openai_es.hpp and pgpe.hpp
// computed here in double, the ranking's rules, the champion and the statistics, the same state at any thread
// count, snapshots and checkpoints that resume bit for bit, and the refusal of snapshots of another job.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "es/distribution.hpp"
#include "es/engine.hpp"
#include "snapshot_compare.hpp"
#include "tasks/analytic.hpp"

namespace evo::es {
namespace {

using evo::testing::compile_or_die;
using evo::testing::engine_or_die;
using evo::testing::expect_same_snapshot;
using evo::testing::expect_same_stats;

v1::JobSpec make(const char* task, const char* strategy, int length, int pairs) {
  v1::JobSpec s;
  s.set_task(task);
  s.set_dimensions(length);
  s.mutable_es()->set_strategy(strategy);
  s.mutable_es()->set_population(2 * pairs);
  return s;
}

// A snapshot of generation 4 of the job with a centre (of genes up to `amplitude`), stds and optimiser state
// that no run produced.
Snapshot made_up_state(const JobModel& m, float amplitude) {
  Snapshot s;
  s.strategy = m.strategy;
  s.generation = 4;
  s.stats.generation = 4;
  s.stats.evaluations = 5 * (m.lambda + 1);
  const auto L = static_cast<std::size_t>(m.length);
  for (std::size_t k = 0; k < L; ++k) {
    const float t = static_cast<float>(k) + 1.0f;
    s.center.push_back(std::sin(t) * amplitude);
    if (m.strategy == Strategy::kPgpe) {
      s.stdev.push_back(0.05f + 0.01f * static_cast<float>(k % 7));
      s.velocity.push_back(0.02f * std::cos(t));
    } else {
      s.adam_m.push_back(0.01f * std::cos(t));
      s.adam_v.push_back(1e-4f * (1.0f + static_cast<float>(k % 3)));
    }
  }
  s.champion = no_champion();
  return s;
}

// Generation g's deviate of gene k in pair p, as the engine draws it.
double deviate(const JobModel& m, std::uint32_t g, int p, int k) {
  return normal_draw(m.seed, g, static_cast<std::uint32_t>(p), static_cast<std::uint32_t>(k), Purpose::kPerturbation);
}

// The centred ranks of sphere fitness -sum x^2 of `samples` (best 0.5, worst -0.5; no ties arise here).
std::vector<double> centred_ranks_on_sphere(const std::vector<std::vector<float>>& samples) {
  const std::size_t n = samples.size();
  std::vector<double> fitness(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (float x : samples[i]) fitness[i] -= static_cast<double>(x) * x;
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return fitness[a] > fitness[b]; });
  std::vector<double> u(n);
  for (std::size_t r = 0; r < n; ++r) u[order[r]] = static_cast<double>(n - 1 - r) / static_cast<double>(n - 1) - 0.5;
  return u;
}

// Generation g's samples: pair p's centre + d and centre - d, d[k] = scale[k] eps.
std::vector<std::vector<float>> samples_of(const JobModel& m, std::uint32_t g, const std::vector<float>& centre,
                                           const std::vector<float>& scale) {
  std::vector<std::vector<float>> rows;
  for (int p = 0; p < m.lambda / 2; ++p) {
    std::vector<float> plus, minus;
    for (int k = 0; k < m.length; ++k) {
      const float d = scale[static_cast<std::size_t>(k)] * static_cast<float>(deviate(m, g, p, k));
      plus.push_back(centre[static_cast<std::size_t>(k)] + d);
      minus.push_back(centre[static_cast<std::size_t>(k)] - d);
    }
    rows.push_back(plus);
    rows.push_back(minus);
  }
  return rows;
}

TEST(OpenAiEs, AnUpdateIsAdamOnTheRankWeightedMeanOfTheDeviates) {
  v1::JobSpec spec = make("sphere", "openai-es", 9, 5);
  spec.mutable_es()->mutable_openai()->set_sigma(0.3f);
  spec.mutable_es()->mutable_openai()->set_weight_decay(0.05f);
  const JobModel m = compile_or_die(spec);
  const OpenAiEsParams& o = m.openai;
  const Snapshot before = made_up_state(m, 2.0f);
  auto e = engine_or_die(spec, Backend::kCpu);
  ASSERT_TRUE(e->restore(before).is_ok());
  ASSERT_TRUE(e->step());
  const Snapshot after = *e->snapshot();

  // generation 5, Adam's update 6
  const std::vector<float> sigma(static_cast<std::size_t>(m.length), o.sigma);
  const std::vector<double> u = centred_ranks_on_sphere(samples_of(m, 5, before.center, sigma));
  const double step =
      o.learning_rate * std::sqrt(1.0 - std::pow(double{o.beta2}, 6)) / (1.0 - std::pow(double{o.beta1}, 6));
  for (int k = 0; k < m.length; ++k) {
    const auto i = static_cast<std::size_t>(k);
    double g = 0.0;
    for (int p = 0; p < m.lambda / 2; ++p) g += (u[2 * p] - u[2 * p + 1]) * deviate(m, 5, p, k);
    g /= m.lambda;
    const double descent = -g + o.weight_decay * before.center[i];
    const double am = o.beta1 * before.adam_m[i] + (1.0 - o.beta1) * descent;
    const double av = o.beta2 * before.adam_v[i] + (1.0 - o.beta2) * descent * descent;
    EXPECT_NEAR(after.adam_m[i], am, 1e-6) << "gene " << k;
    EXPECT_NEAR(after.adam_v[i], av, 1e-8) << "gene " << k;
    EXPECT_NEAR(after.center[i], before.center[i] - step * am / (std::sqrt(av) + o.epsilon), 1e-5) << "gene " << k;
  }
}

TEST(Pgpe, AnUpdateMovesTheCentreByClipUpAndTheStdsByTheirClippedGradient) {
  for (const float max_speed : {0.15f, 0.01f}) {  // the second binds the speed limit
    v1::JobSpec spec = make("sphere", "pgpe", 11, 6);
    spec.mutable_es()->mutable_pgpe()->set_max_speed(max_speed);
    spec.mutable_es()->mutable_pgpe()->set_center_learning_rate(0.05f);
    spec.mutable_es()->mutable_pgpe()->set_stdev_learning_rate(1.0f);  // enough for some stds to reach their limits
    const JobModel m = compile_or_die(spec);
    const PgpeParams& q = m.pgpe;
    // near the optimum, where the samples' spread decides their ranks (further out, where the sphere is nearly
    // linear across them, each pair's ranks mirror each other and the stds keep still)
    const Snapshot before = made_up_state(m, 0.02f);
    auto e = engine_or_die(spec, Backend::kCpu);
    ASSERT_TRUE(e->restore(before).is_ok());
    ASSERT_TRUE(e->step());
    const Snapshot after = *e->snapshot();

    const std::vector<double> u = centred_ranks_on_sphere(samples_of(m, 5, before.center, before.stdev));
    const int n = m.lambda / 2;
    std::vector<double> grad(static_cast<std::size_t>(m.length));
    double grad_squares = 0.0;
    bool clipped_stdev = false;
    for (int k = 0; k < m.length; ++k) {
      const auto i = static_cast<std::size_t>(k);
      const double sigma = before.stdev[i];
      double mu_sum = 0.0, sigma_sum = 0.0;
      for (int p = 0; p < n; ++p) {
        const double d = static_cast<float>(sigma * deviate(m, 5, p, k));
        mu_sum += 0.5 * (u[2 * p] - u[2 * p + 1]) * d;
        sigma_sum += 0.5 * (u[2 * p] + u[2 * p + 1]) * (d * d - sigma * sigma);
      }
      grad[i] = mu_sum / n;
      grad_squares += grad[i] * grad[i];
      const double moved = sigma + q.stdev_learning_rate * sigma_sum / (n * sigma);
      const double limited = std::clamp(moved, (1.0 - q.stdev_max_change) * sigma, (1.0 + q.stdev_max_change) * sigma);
      clipped_stdev = clipped_stdev || limited != moved;
      EXPECT_NEAR(after.stdev[i], limited, 1e-6) << "gene " << k;
    }
    EXPECT_TRUE(clipped_stdev) << "no std reached its limit, so the case does not test it";
    std::vector<double> velocity(grad.size());
    double speed_squares = 0.0;
    for (std::size_t i = 0; i < grad.size(); ++i) {
      velocity[i] = q.momentum * before.velocity[i] + q.center_learning_rate * grad[i] / std::sqrt(grad_squares);
      speed_squares += velocity[i] * velocity[i];
    }
    const double speed = std::sqrt(speed_squares);
    EXPECT_EQ(speed > max_speed, max_speed < 0.1f) << "speed " << speed;
    for (std::size_t i = 0; i < grad.size(); ++i) {
      const double v = speed > max_speed ? velocity[i] * max_speed / speed : velocity[i];
      EXPECT_NEAR(after.velocity[i], v, 1e-6) << "gene " << i;
      EXPECT_NEAR(after.center[i], before.center[i] + v, 1e-6) << "gene " << i;
    }
  }
}

// A host state of 6 samples of 2 genes, laid out as the engines lay theirs.
struct SmallState {
  DistributionConstants c{};
  std::vector<char> arena;
  DistributionView v{};

  SmallState() {
    c.strategy = Strategy::kOpenAiEs;
    c.length = 2;
    c.row_stride = kRowAlignFloats;
    c.pairs = 3;
    c.samples = 6;
    c.rows = 8;
    gpu::Carver counter(nullptr);
    lay_out_distribution(c, counter, v);
    arena.assign(counter.used(), 0);
    gpu::Carver carver(arena.data());
    lay_out_distribution(c, carver, v);
    *v.champion = no_champion();
    for (int r = 0; r < c.rows; ++r) row_of(c, v, r)[0] = static_cast<float>(r);
  }
};

TEST(Distribution, CentredRanksPutNonFiniteLastAndBreakTiesByRow) {
  SmallState s;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float fitness[] = {1.0f, nan, 3.0f, 3.0f, -std::numeric_limits<float>::infinity(), 2.0f, 2.5f};
  std::copy(std::begin(fitness), std::end(fitness), s.v.fitness);
  rank_ref(s.c, s.v, 7);
  EXPECT_EQ(std::vector<int>(s.v.ranked, s.v.ranked + 6), (std::vector<int>{2, 3, 5, 0, 1, 4}));
  const double utility[] = {-0.1, -0.3, 0.5, 0.3, -0.5, 0.1};  // rank / 5 - 0.5, rank 5 the best
  for (int r = 0; r < 6; ++r) EXPECT_NEAR(s.v.utility[r], utility[r], 1e-7) << "row " << r;
  // statistics of the four finite samples; the centre (row 6, 2.5) is not the best, row 2 is, and its genes
  // are now the champion's (row 7)
  const GenerationStats& st = *s.v.stats;
  EXPECT_EQ(st.finite, 4);
  EXPECT_EQ(st.max, 3.0f);
  EXPECT_EQ(st.min, 1.0f);
  EXPECT_DOUBLE_EQ(st.mean, 2.25);
  EXPECT_EQ(st.center_fitness, 2.5f);
  EXPECT_EQ(st.best_entry, 2);
  EXPECT_EQ(st.evaluations, 7);
  EXPECT_EQ(s.v.champion->slot, 7);
  EXPECT_EQ(s.v.champion->fitness, 3.0f);
  EXPECT_EQ(s.v.champion->generation, 7);
  EXPECT_EQ(row_of(s.c, s.v, 7)[0], 2.0f);

  // a centre strictly better than every sample is the generation's best and the new champion
  s.v.fitness[6] = 4.0f;
  rank_ref(s.c, s.v, 8);
  EXPECT_EQ(s.v.stats->best_entry, 6);
  EXPECT_EQ(s.v.champion->fitness, 4.0f);
  EXPECT_EQ(row_of(s.c, s.v, 7)[0], 6.0f);
  // one that ties the best sample is not
  s.v.fitness[2] = 4.0f;
  rank_ref(s.c, s.v, 9);
  EXPECT_EQ(s.v.stats->best_entry, 2);
  EXPECT_EQ(s.v.champion->generation, 8);  // 4 is not better than 4
}

// Evaluates the sphere on the host, with NaN for every third row and -inf for every fifth, and keeps the
// generations it was asked for.
class PoisonedSphere final : public TaskEvaluator {
 public:
  bool reads_device_genomes() const override { return false; }
  Status evaluate(std::int64_t generation, const tasks::GenomeBatch& batch, float* fitness) override {
    generations.push_back(generation);
    tasks::evaluate_analytic_ref(AnalyticFunction::kSphere, batch, fitness, one_thread_);
    for (int i = 0; i < batch.count; ++i) {
      if (i % 3 == 0) fitness[i] = std::numeric_limits<float>::quiet_NaN();
      if (i % 5 == 4) fitness[i] = -std::numeric_limits<float>::infinity();
    }
    return Status::ok();
  }

  std::vector<std::int64_t> generations;  // of every call

 private:
  ThreadPool one_thread_{1};
};

// The champion is the best row of every generation so far, samples and centres, and its genes score its
// fitness; the statistics count M + 1 evaluations a generation, and report the centre's fitness.
TEST(Distribution, TheChampionIsTheBestRowEverEvaluatedAndScoresItsFitness) {
  for (const char* strategy : {"openai-es", "pgpe"}) {
    const v1::JobSpec spec = make("sphere", strategy, 13, 4);
    const JobModel m = compile_or_die(spec);
    auto e = engine_or_die(spec, Backend::kCpu);
    auto stats = e->start();
    ASSERT_TRUE(stats);
    ThreadPool one(1);
    float best = -std::numeric_limits<float>::infinity();
    std::vector<float> centre = e->snapshot()->center;
    for (int g = 0; g <= 30; ++g) {
      const std::string at = std::string(strategy) + " generation " + std::to_string(g);
      best = std::max({best, stats->max, stats->center_fitness});
      const Snapshot s = *e->snapshot();
      evo::testing::expect_champion_is_snapshots(*e, at);
      EXPECT_EQ(stats->evaluations, (g + 1) * (m.lambda + 1)) << at;
      EXPECT_EQ(s.champion.fitness, best) << at;
      EXPECT_EQ(s.champion.slot, m.lambda + 1) << at;
      const std::int32_t row = 0;
      float scored = 0.0f;
      tasks::evaluate_analytic_ref(m.task, {s.champion_genes.data(), m.length, m.length, &row, 1}, &scored, one);
      EXPECT_EQ(scored, s.champion.fitness) << at;
      if (g > 0) {  // the centre evaluated in generation g is the one generation g - 1 left
        float centre_fitness = 0.0f;
        tasks::evaluate_analytic_ref(m.task, {centre.data(), m.length, m.length, &row, 1}, &centre_fitness, one);
        EXPECT_EQ(stats->center_fitness, centre_fitness) << at;
      }
      centre = s.center;
      stats = e->step();
      ASSERT_TRUE(stats);
    }
  }
}

TEST(Distribution, NonFiniteFitnessRanksLastAndIsNeverTheChampion) {
  for (const char* strategy : {"openai-es", "pgpe"}) {
    const v1::JobSpec spec = make("sphere", strategy, 5, 6);
    PoisonedSphere poisoned;
    auto e = make_cpu_engine(compile_or_die(spec), &poisoned);
    ASSERT_TRUE(e);
    auto stats = (*e)->start();
    for (int g = 0; g < 20; ++g) {
      ASSERT_TRUE(stats);
      EXPECT_EQ(stats->finite, 7) << strategy;  // samples 1, 2, 5, 7, 8, 10, 11 of 12
      EXPECT_TRUE(std::isfinite(stats->max) && std::isfinite(stats->mean) && std::isfinite(stats->best_ever));
      EXPECT_TRUE(std::isnan(stats->center_fitness));  // row 12
      stats = (*e)->step();
    }
    const Snapshot end = *(*e)->snapshot();
    for (float x : end.center) EXPECT_TRUE(std::isfinite(x)) << strategy;
    std::vector<std::int64_t> every(21);
    std::iota(every.begin(), every.end(), 0);
    EXPECT_EQ(poisoned.generations, every) << strategy << ": each generation's rows, once, in order";
  }
}

// The state after every generation, from start() on.
std::vector<Snapshot> history(const v1::JobSpec& spec, int generations) {
  std::vector<Snapshot> states;
  auto e = engine_or_die(spec, Backend::kCpu);
  EXPECT_TRUE(e->start());
  states.push_back(*e->snapshot());
  for (int g = 1; g <= generations; ++g) {
    EXPECT_TRUE(e->step());
    states.push_back(*e->snapshot());
  }
  return states;
}

TEST(Distribution, SameStateAfterEveryGenerationAtAnyThreadCount) {
  for (const char* strategy : {"openai-es", "pgpe"}) {
    v1::JobSpec spec = make("rastrigin", strategy, 9000, 5);  // three chunks of the sums of squares
    spec.set_threads(1);
    const std::vector<Snapshot> one = history(spec, 12);
    for (int threads : {2, 3, 8}) {
      spec.set_threads(threads);
      const std::vector<Snapshot> other = history(spec, 12);
      for (std::size_t g = 0; g < one.size(); ++g) {
        expect_same_snapshot(
            one[g], other[g],
            std::string(strategy) + " " + std::to_string(threads) + " threads, generation " + std::to_string(g));
      }
    }
    spec.set_seed(2);
    EXPECT_NE(one.back().center, history(spec, 12).back().center) << strategy;
  }
}

TEST(Distribution, SnapshotsAndCheckpointsResumeBitForBit) {
  constexpr int kEnd = 40;
  const evo::testing::TempDir dir;
  for (const char* strategy : {"openai-es", "pgpe"}) {
    for (auto [length, pairs] : {std::pair{1, 1}, {7, 3}, {255, 16}}) {
      const v1::JobSpec spec = make("ackley", strategy, length, pairs);
      const std::string name = std::string(strategy) + " L " + std::to_string(length);
      const std::vector<Snapshot> straight = history(spec, kEnd);
      for (int k : {0, 17}) {
        auto first = engine_or_die(spec, Backend::kCpu);
        ASSERT_TRUE(first->start());
        for (int g = 1; g <= k; ++g) ASSERT_TRUE(first->step());
        const Snapshot back = evo::testing::through_checkpoint(*first->snapshot(), dir.file("job.ckpt"));
        expect_same_snapshot(straight[static_cast<std::size_t>(k)], back, name + " read back at " + std::to_string(k));
        first.reset();
        // a fresh engine, and one that ran other generations, both take the state and carry on
        auto fresh = engine_or_die(spec, Backend::kCpu);
        auto running = engine_or_die(spec, Backend::kCpu);
        ASSERT_TRUE(running->start() && running->step() && running->step());
        for (Engine* e : {fresh.get(), running.get()}) {
          const Status restored = e->restore(back);
          ASSERT_TRUE(restored.is_ok()) << restored.message();
          for (int g = k + 1; g <= kEnd; ++g) {
            const auto stats = e->step();
            ASSERT_TRUE(stats);
            expect_same_stats(straight[static_cast<std::size_t>(g)].stats, *stats,
                              name + " generation " + std::to_string(g));
          }
          expect_same_snapshot(straight.back(), *e->snapshot(), name + " resumed at " + std::to_string(k));
        }
      }
    }
  }
}

// What restore says of `s` on an engine of `spec` (empty if it took it).
std::string refusal(const v1::JobSpec& spec, const Snapshot& s) {
  auto e = engine_or_die(spec, Backend::kCpu);
  const Status restored = e->restore(s);
  return restored.is_ok() ? "" : restored.message();
}

TEST(Distribution, RestoreRefusesTheStateOfAnotherJobNamingTheField) {
  const v1::JobSpec openai = make("sphere", "openai-es", 7, 3);
  const v1::JobSpec pgpe = make("sphere", "pgpe", 7, 3);
  const v1::JobSpec ga = make("sphere", "ga", 7, 3);
  const Snapshot good = history(openai, 3).back();
  ASSERT_EQ(refusal(openai, good), "");
  EXPECT_EQ(refusal(pgpe, good), "snapshot: strategy = \"openai-es\" is not this job's es.strategy \"pgpe\"");
  EXPECT_EQ(refusal(ga, good), "snapshot: strategy = \"openai-es\" is not this job's es.strategy \"ga\"");
  EXPECT_EQ(refusal(openai, history(ga, 1).back()),
            "snapshot: strategy = \"ga\" is not this job's es.strategy \"openai-es\"");
  EXPECT_EQ(refusal(make("sphere", "openai-es", 8, 3), good), "snapshot: center has 7 values, the job needs L = 8");
  Snapshot s = good;
  s.stdev = s.center;
  EXPECT_EQ(refusal(openai, s), "snapshot: stdev has 7 values, but es.strategy \"openai-es\" has no stdev");
  s = good;
  s.adam_v.pop_back();
  EXPECT_EQ(refusal(openai, s), "snapshot: adam_v has 6 values, the job needs L = 7");
  s = good;
  s.parent_slot = {0};
  EXPECT_EQ(refusal(openai, s), "snapshot: parent_slot has 1 values, but es.strategy \"openai-es\" has no parent_slot");
  s = good;
  s.champion.slot = 3;
  EXPECT_EQ(refusal(openai, s),
            "snapshot: champion.slot = 3 is not -1 (no champion yet) or the champion's row M + 1 = 7");
  s = good;
  s.champion_genes.pop_back();
  EXPECT_EQ(refusal(openai, s), "snapshot: champion_genes has 6 values, the job needs L = 7");
  s = good;
  s.stats.generation = 2;
  EXPECT_EQ(refusal(openai, s), "snapshot: stats.generation = 2 is not the snapshot's generation = 3");
  // a refused snapshot leaves the state as it was
  auto e = engine_or_die(openai, Backend::kCpu);
  ASSERT_TRUE(e->start());
  const Snapshot before = *e->snapshot();
  ASSERT_FALSE(e->restore(s).is_ok());
  expect_same_snapshot(before, *e->snapshot(), "after a refused restore");
}

}  // namespace
}  // namespace evo::es
