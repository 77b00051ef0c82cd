#include "evo/job_spec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>

namespace evo {
namespace {

TEST(JobSpec, DefaultsAreThePapers) {
  const auto m = compile_job(JobSpec{});
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->mu, 100);
  EXPECT_EQ(m->lambda, 100);
  EXPECT_EQ(m->elite_count, 20);
  EXPECT_EQ(m->slots, 201);
  EXPECT_EQ(m->row_stride, 32);
  // the floats 0.7f = 11744051 / 2^24 and 0.01f = 0.00999999977648... of 2^32, rounded
  EXPECT_EQ(m->crossover_threshold, 11744051ull * 256);
  EXPECT_EQ(m->mutation_threshold, 42949672ull);
  EXPECT_FLOAT_EQ(m->lower, -5.12f);
  EXPECT_FLOAT_EQ(m->upper, 5.12f);
}

TEST(JobSpec, RowStrideRoundsUpTo128Bytes) {
  for (const auto& [dims, stride] : {std::pair{1, 32}, {7, 32}, {32, 32}, {33, 64}, {1025, 1056}}) {
    JobSpec s;
    s.dimensions = dims;
    const auto m = compile_job(s);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->row_stride, stride) << dims;
  }
}

TEST(JobSpec, WalkSizesTheGenomeFromTheRobotAndTheNetwork) {
  JobSpec s;
  s.task = "walk";
  s.walk.hidden = 8;
  const auto m = compile_job(s);
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->kind, TaskKind::kWalk);
  // the humanoid: 39 sensors, 15 actuators; 8 x (39 + 8 + 1) + 15 x (8 + 1) genes
  EXPECT_EQ(m->controller.inputs, 39);
  EXPECT_EQ(m->controller.outputs, 15);
  EXPECT_EQ(m->length, 8 * 48 + 15 * 9);
  EXPECT_EQ(m->row_stride, 544);  // 519 rounded up to 32
  EXPECT_FLOAT_EQ(m->lower, -1.0f);
  s.walk.robot = "nosuch";
  EXPECT_NE(compile_job(s).status().message().find("robot = \"nosuch\""), std::string::npos);
}

TEST(JobSpec, GoalAddsItsSensorsAndDrawsOneDestinationPerTrialInTheRing) {
  JobSpec s;
  s.task = "goal";
  s.walk.hidden = 8;
  s.goal.trials = 40;
  s.goal.min_distance = 2.0f;
  s.goal.max_distance = 5.0f;
  const auto m = compile_job(s);
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->kind, TaskKind::kGoal);
  EXPECT_EQ(m->controller.inputs, 39 + kGoalSensors);
  EXPECT_EQ(m->length, 8 * (42 + 8 + 1) + 15 * 9);
  ASSERT_EQ(m->destinations.size(), 40u);
  int left = 0, ahead = 0;
  for (const Destination& d : m->destinations) {
    const double r = std::sqrt(d.x * d.x + d.y * d.y);
    EXPECT_GE(r, 2.0);
    EXPECT_LE(r, 5.0);
    left += d.y > 0;
    ahead += d.x > 0;
  }
  // all around the start, not in one quadrant (a fair coin gives 12..28 of 40 with p > 0.99)
  EXPECT_GT(left, 11);
  EXPECT_LT(left, 29);
  EXPECT_GT(ahead, 11);
  EXPECT_LT(ahead, 29);
  // a pure function of the seed
  const auto again = compile_job(s);
  ASSERT_TRUE(again) << again.status().message();
  EXPECT_EQ(std::memcmp(again->destinations.data(), m->destinations.data(), 40 * sizeof(Destination)), 0);
  s.seed = 2;
  const auto other = compile_job(s);
  ASSERT_TRUE(other) << other.status().message();
  EXPECT_NE(std::memcmp(other->destinations.data(), m->destinations.data(), 40 * sizeof(Destination)), 0);
}

TEST(JobSpec, ProbabilityOneAlwaysFiresAndZeroNever) {
  JobSpec s;
  s.es.mutation_rate = 1.0f;
  s.es.crossover_rate = 0.0f;
  const auto m = compile_job(s);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->mutation_threshold, 1ull << 32);  // every 32-bit word is below it
  EXPECT_EQ(m->crossover_threshold, 0u);         // none is
}

struct BadCase {
  const char* name;
  std::function<void(JobSpec&)> edit;
  const char* field;  // must appear in the message
  const char* limit;  // must appear in the message
};

class BadSpec : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadSpec, IsRejectedNamingFieldValueAndLimit) {
  JobSpec s;
  GetParam().edit(s);
  const auto m = compile_job(s);
  ASSERT_FALSE(m);
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  const std::string& msg = m.status().message();
  EXPECT_NE(msg.find(GetParam().field), std::string::npos) << msg;
  EXPECT_NE(msg.find(GetParam().limit), std::string::npos) << msg;
}

const float kNan = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

INSTANTIATE_TEST_SUITE_P(
    Fields, BadSpec,
    ::testing::Values(
        BadCase{"population_1", [](JobSpec& s) { s.es.population = 1; }, "es.population = 1", "[2, 16777216]"},
        BadCase{"population_huge", [](JobSpec& s) { s.es.population = 1 << 25; }, "es.population = 33554432",
                "[2, 16777216]"},
        BadCase{"offspring_negative", [](JobSpec& s) { s.es.offspring = -3; }, "es.offspring = -3", "[1, 16777216]"},
        BadCase{"crossover_above_1", [](JobSpec& s) { s.es.crossover_rate = 1.5f; }, "es.crossover_rate = 1.5",
                "[0, 1]"},
        BadCase{"crossover_nan", [](JobSpec& s) { s.es.crossover_rate = kNan; }, "es.crossover_rate = nan", "[0, 1]"},
        BadCase{"mutation_negative", [](JobSpec& s) { s.es.mutation_rate = -0.1f; }, "es.mutation_rate = -0.1",
                "[0, 1]"},
        BadCase{"elite_above_1", [](JobSpec& s) { s.es.elite_fraction = 2.0f; }, "es.elite_fraction = 2", "[0, 1]"},
        BadCase{"sigma_negative", [](JobSpec& s) { s.es.mutation_sigma = -1.0f; }, "es.mutation_sigma = -1",
                "[0, 1e18]"},
        BadCase{"sigma_inf", [](JobSpec& s) { s.es.mutation_sigma = kInf; }, "es.mutation_sigma = inf", "finite"},
        BadCase{"dimensions_0", [](JobSpec& s) { s.dimensions = 0; }, "dimensions = 0", "[1, 268435456]"},
        BadCase{"lower_nan", [](JobSpec& s) { s.lower = kNan; }, "lower = nan", "finite"},
        BadCase{"upper_nan", [](JobSpec& s) { s.upper = kNan; }, "upper = nan", "finite"},
        BadCase{"upper_inf", [](JobSpec& s) { s.upper = kInf; }, "upper = inf", "finite"},
        BadCase{"lower_not_below_upper", [](JobSpec& s) { s.lower = 1.0f, s.upper = 1.0f; }, "lower = 1",
                "below upper = 1"},
        BadCase{"init_sigma_zero", [](JobSpec& s) { s.init_sigma = 0.0f; }, "init_sigma = 0", "(0, 1e18]"},
        BadCase{"generations_0", [](JobSpec& s) { s.generations = 0; }, "budget.generations = 0", "[1, 2147483647]"},
        BadCase{"target_nan", [](JobSpec& s) { s.target_fitness = kNan; }, "budget.target_fitness = nan", "finite"},
        BadCase{"max_seconds_0", [](JobSpec& s) { s.max_seconds = 0.0; }, "budget.max_seconds = 0", "(0, 1e9]"},
        BadCase{"robot_file_garbage", [](JobSpec& s) { s.task = "walk", s.walk.robot_file = "robot x\nbody"; },
                "walk.robot_file:", ": "},
        BadCase{"threads_negative", [](JobSpec& s) { s.threads = -1; }, "threads = -1", "[0, 1024]"},
        BadCase{"task_unknown", [](JobSpec& s) { s.task = "griewank"; }, "task = \"griewank\"",
                "sphere, rastrigin, rosenbrock, ackley, walk"},
        BadCase{"walk_hidden_0", [](JobSpec& s) { s.task = "walk", s.walk.hidden = 0; }, "walk.hidden = 0",
                "[1, 8192]"},
        BadCase{"walk_seconds_negative", [](JobSpec& s) { s.task = "walk", s.walk.seconds = -1.0f; },
                "walk.seconds = -1", "(0, 3600]"},
        BadCase{"walk_control_every_0", [](JobSpec& s) { s.task = "walk", s.walk.control_every = 0; },
                "walk.control_every = 0", "[1, 1000]"},
        BadCase{"goal_trials_0", [](JobSpec& s) { s.task = "goal", s.goal.trials = 0; }, "goal.trials = 0", "[1, 64]"},
        BadCase{"goal_min_negative", [](JobSpec& s) { s.task = "goal", s.goal.min_distance = -1.0f; },
                "goal.min_distance = -1", "[0, 100]"},
        BadCase{"goal_max_below_min", [](JobSpec& s) { s.task = "goal", s.goal.max_distance = 1.0f; },
                "goal.max_distance = 1", "at least goal.min_distance = 2"},
        BadCase{"walk_fall_fraction_1", [](JobSpec& s) { s.task = "walk", s.walk.fall_height_fraction = 1.0f; },
                "walk.fall_height_fraction = 1", "[0, 1)"}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace evo
