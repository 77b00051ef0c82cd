#include "evo/job_spec.hpp"
#include "evo/spec_rules.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace evo {
namespace {

TEST(JobSpec, DefaultsAreThePapers) {
  const auto m = compile_job(v1::JobSpec{});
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
    v1::JobSpec s;
    s.set_dimensions(dims);
    const auto m = compile_job(s);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->row_stride, stride) << dims;
  }
}

TEST(JobSpec, WalkSizesTheGenomeFromTheRobotAndTheNetwork) {
  v1::JobSpec s;
  s.set_task("walk");
  s.mutable_walk()->set_hidden(8);
  const auto m = compile_job(s);
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->kind, TaskKind::kWalk);
  // the humanoid: 39 sensors, 15 actuators; 8 x (39 + 8 + 1) + 15 x (8 + 1) genes
  EXPECT_EQ(m->controller.inputs, 39);
  EXPECT_EQ(m->controller.outputs, 15);
  EXPECT_EQ(m->length, 8 * 48 + 15 * 9);
  EXPECT_EQ(m->row_stride, 544);  // 519 rounded up to 32
  EXPECT_FLOAT_EQ(m->lower, -1.0f);
  s.mutable_walk()->set_robot("nosuch");
  EXPECT_NE(compile_job(s).status().message().find("robot = \"nosuch\""), std::string::npos);
}

// Every destination lies in the ring [lo, hi] m, and they lie all around the start, not in one quadrant: of n, a
// fair coin puts within 3 standard deviations (sqrt(n) / 2) of n / 2 to the left and ahead with p > 0.99.
void expect_spread_in_ring(const std::vector<Destination>& destinations, double lo, double hi) {
  int left = 0, ahead = 0;
  for (const Destination& d : destinations) {
    const double r = std::sqrt(d.x * d.x + d.y * d.y);
    EXPECT_GE(r, lo);
    EXPECT_LE(r, hi);
    left += d.y > 0;
    ahead += d.x > 0;
  }
  const double n = static_cast<double>(destinations.size());
  EXPECT_LT(std::abs(left - n / 2), 1.5 * std::sqrt(n));
  EXPECT_LT(std::abs(ahead - n / 2), 1.5 * std::sqrt(n));
}

TEST(JobSpec, GoalAddsItsSensorsAndDrawsOneDestinationPerTrialInTheRing) {
  v1::JobSpec s;
  s.set_task("goal");
  s.mutable_walk()->set_hidden(8);
  s.mutable_goal()->set_trials(40);
  s.mutable_goal()->set_min_distance(2.0f);
  s.mutable_goal()->set_max_distance(5.0f);
  const auto m = compile_job(s);
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->kind, TaskKind::kGoal);
  EXPECT_EQ(m->controller.inputs, 39 + kGoalSensors);
  EXPECT_EQ(m->length, 8 * (42 + 8 + 1) + 15 * 9);
  ASSERT_EQ(m->destinations.size(), 40u);
  expect_spread_in_ring(m->destinations, 2.0, 5.0);
  // a pure function of the seed
  const auto again = compile_job(s);
  ASSERT_TRUE(again) << again.status().message();
  EXPECT_EQ(std::memcmp(again->destinations.data(), m->destinations.data(), 40 * sizeof(Destination)), 0);
  s.set_seed(2);
  const auto other = compile_job(s);
  ASSERT_TRUE(other) << other.status().message();
  EXPECT_NE(std::memcmp(other->destinations.data(), m->destinations.data(), 40 * sizeof(Destination)), 0);
}

TEST(JobSpec, GoalDrawsTheSameDestinationsAsBeforeTheDrawWasBounded) {
  // Destinations of seed 7 drawn by the unbounded rejection loop that the bounded draw replaced, so that
  // jobs and champions keep theirs: a wide ring (accepted at the first try) and a thin one (after 20 tries).
  v1::GoalSpec g;
  g.set_max_distance(5.0f);
  g.set_min_distance(2.0f);
  const std::vector<Destination> wide = draw_destinations(g, 7, kEvolutionDestinations, 3);
  const std::vector<Destination> wide_before = {
      {-0x1.fb53fap+0, -0x1.a65cbp+1}, {-0x1.7ab9cp-2, 0x1.1a33fe8p+2}, {-0x1.339653p+1, 0x1.c8a491p+1}};
  ASSERT_EQ(wide.size(), 3u);
  EXPECT_EQ(std::memcmp(wide.data(), wide_before.data(), 3 * sizeof(Destination)), 0);
  g.set_min_distance(4.9f);
  const std::vector<Destination> thin = draw_destinations(g, 7, kEvolutionDestinations, 3);
  const std::vector<Destination> thin_before = {
      {-0x1.394a5dp+2, -0x1.8fb708p-2}, {0x1.338f78p+2, 0x1.142cap+0}, {-0x1.9d296p-4, 0x1.3d1a2fp+2}};
  ASSERT_EQ(thin.size(), 3u);
  EXPECT_EQ(std::memcmp(thin.data(), thin_before.data(), 3 * sizeof(Destination)), 0);
}

TEST(JobSpec, GoalRingOfZeroWidthDrawsDestinationsOnTheCircle) {
  // min_distance == max_distance left the rejection draw nothing to accept, and SubmitJob never returned
  v1::JobSpec s;
  s.set_task("goal");
  s.mutable_walk()->set_hidden(4);
  s.mutable_goal()->set_trials(64);
  s.mutable_goal()->set_min_distance(3.0f);
  s.mutable_goal()->set_max_distance(3.0f);
  const auto m = compile_job(s);
  ASSERT_TRUE(m) << m.status().message();
  ASSERT_EQ(m->destinations.size(), 64u);
  expect_spread_in_ring(m->destinations, 3.0 - 1e-12, 3.0 + 1e-12);
  const auto again = compile_job(s);
  ASSERT_TRUE(again) << again.status().message();
  EXPECT_EQ(std::memcmp(again->destinations.data(), m->destinations.data(), 64 * sizeof(Destination)), 0);
}

TEST(JobSpec, ProbabilityOneAlwaysFiresAndZeroNever) {
  v1::JobSpec s;
  s.mutable_es()->set_mutation_rate(1.0f);
  s.mutable_es()->set_crossover_rate(0.0f);
  const auto m = compile_job(s);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->mutation_threshold, 1ull << 32);  // every 32-bit word is below it
  EXPECT_EQ(m->crossover_threshold, 0u);         // none is
}

// Whether the field at `path` belongs to `strategy`: the GA's own fields of EsParams, and each distribution
// strategy's message, belong to it alone; every other field to all.
bool of_strategy(const std::string& path, const std::string& strategy) {
  for (const char* ga : {"es.offspring", "es.crossover_rate", "es.mutation_rate", "es.mutation_sigma",
                         "es.elite_fraction", "es.shaping"}) {
    if (path == ga) return strategy == "ga";
  }
  if (path.rfind("es.openai.", 0) == 0) return strategy == "openai-es";
  if (path.rfind("es.pgpe.", 0) == 0) return strategy == "pgpe";
  return true;
}

// compile_job's spec states the whole job: every ruled field of the parts the task and the strategy use is set,
// the others are not, and compiling it again changes nothing (job records and champion files hold it)
TEST(JobSpec, TheCompiledSpecStatesTheWholeJobAndCompilesToItself) {
  for (const char* task : {"sphere", "walk", "goal"}) {
    for (const std::string strategy : {"ga", "openai-es", "pgpe"}) {
      v1::JobSpec s;
      s.set_task(task);
      s.mutable_es()->set_strategy(strategy);
      const auto m = compile_job(s);
      ASSERT_TRUE(m) << task << ": " << m.status().message();
      for (const SpecField& f : spec_fields()) {
        const std::string part = f.parents.empty() ? "" : f.parents.front()->name();
        const bool robot = std::string(task) != "sphere";
        const bool used = of_strategy(f.path, strategy) && !(robot && f.path == "dimensions") &&
                          (part.empty() || part == "es" || part == "budget" ||
                           (std::string(task) != "sphere" && (part == "walk" || part == "physics")) ||
                           (std::string(task) == "goal" && part == "goal"));
        // these get derived values
        const bool derived = f.path == "lower" || f.path == "upper" || f.path == "init_sigma" ||
                             f.path == "es.pgpe.stdev_init" || f.path == "es.pgpe.center_learning_rate";
        const bool no_default = f.rule->default_value().empty() && !derived;
        if (used && !no_default) {
          EXPECT_TRUE(is_set(m->spec, f)) << task << ", " << strategy << ": " << f.path;
        } else if (!used) {
          EXPECT_FALSE(is_set(m->spec, f)) << task << ", " << strategy << ": " << f.path;
        }
      }
      if (strategy == "ga") {
        EXPECT_EQ(m->spec.es().offspring(), 100);
      }
      const auto again = compile_job(m->spec);
      ASSERT_TRUE(again) << again.status().message();
      EXPECT_EQ(again->spec.SerializeAsString(), m->spec.SerializeAsString()) << task << ", " << strategy;
    }
  }
}

// the distribution strategies' defaults are their sources' (proto/evo/v1/evo.proto), PGPE's derived ones
// ClipUp's rules, and the model has the sizes of population / 2 mirrored pairs
TEST(JobSpec, DistributionStrategiesTakeTheirSourcesDefaults) {
  v1::JobSpec s;
  s.mutable_es()->set_strategy("openai-es");
  s.mutable_es()->set_population(64);
  const auto openai = compile_job(s);
  ASSERT_TRUE(openai) << openai.status().message();
  EXPECT_EQ(openai->strategy, Strategy::kOpenAiEs);
  EXPECT_EQ(openai->openai.sigma, 0.02f);
  EXPECT_EQ(openai->openai.learning_rate, 0.01f);
  EXPECT_EQ(openai->openai.weight_decay, 0.005f);
  EXPECT_EQ(openai->openai.beta1, 0.9f);
  EXPECT_EQ(openai->openai.beta2, 0.999f);
  EXPECT_EQ(openai->openai.epsilon, 1e-8f);
  EXPECT_EQ(openai->mu, 1);
  EXPECT_EQ(openai->lambda, 64);
  EXPECT_EQ(openai->slots, 66);  // the samples, the centre, the champion

  s.mutable_es()->set_strategy("pgpe");
  s.set_dimensions(100);
  const auto pgpe = compile_job(s);
  ASSERT_TRUE(pgpe) << pgpe.status().message();
  EXPECT_EQ(pgpe->strategy, Strategy::kPgpe);
  EXPECT_EQ(pgpe->pgpe.max_speed, 0.15f);
  EXPECT_EQ(pgpe->pgpe.center_learning_rate, 0.075f);                         // max_speed / 2
  EXPECT_EQ(pgpe->pgpe.stdev_init, static_cast<float>(15.0 * 0.15f / 10.0));  // 15 max_speed / sqrt(L)
  EXPECT_EQ(pgpe->pgpe.momentum, 0.9f);
  EXPECT_EQ(pgpe->pgpe.stdev_learning_rate, 0.1f);
  EXPECT_EQ(pgpe->pgpe.stdev_max_change, 0.2f);
  EXPECT_EQ(pgpe->spec.es().pgpe().stdev_init(), pgpe->pgpe.stdev_init);  // written into the record
  // a value given wins over the derived one
  s.mutable_es()->mutable_pgpe()->set_stdev_init(0.5f);
  EXPECT_EQ(compile_job(s)->pgpe.stdev_init, 0.5f);
}

// the one table: every default is within its own rule, and the names this build maps to enums are the
// rules' choices
TEST(JobSpec, EveryDefaultPassesItsRuleAndEveryChoiceIsKnown) {
  v1::JobSpec all;
  fill_spec_defaults(all);
  EXPECT_TRUE(check_spec_fields(all).is_ok()) << check_spec_fields(all).message();
  const auto choices = [](const char* path) {
    std::vector<std::string> names;
    for (const std::string& c : find_spec_field(path)->rule->choices()) names.push_back(c);
    return names;
  };
  const auto names = [](const auto& table) {
    std::vector<std::string> out;
    for (const auto& [name, value] : table) out.push_back(name);
    return out;
  };
  EXPECT_EQ(choices("es.shaping"), names(kShapingNames));
  EXPECT_EQ(choices("es.strategy"), names(kStrategyNames));
  EXPECT_EQ(choices("init"), names(kInitNames));
  EXPECT_EQ(choices("backend"), names(kBackendNames));
  EXPECT_EQ(choices("walk.placement"), names(kPlacementNames));
  EXPECT_EQ(choices("physics.stepper"), names(kStepperNames));
  EXPECT_EQ(choices("walk.fitness"), names(kWalkFitnessNames));
  EXPECT_EQ(choices("walk.aggregate"), names(kAggregateNames));
  EXPECT_EQ(choices("walk.actuation"), names(kActuationNames));
  for (const std::string& task : choices("task")) {
    v1::JobSpec s;
    s.set_task(task);
    EXPECT_TRUE(compile_job(s)) << task;
  }
}

// the defaults of the world are the ones docs/PHYSICS.md measured, and the paper's episode
TEST(JobSpec, PhysicsAndEpisodeDefaults) {
  const PhysicsParams p = physics_params({});
  EXPECT_EQ(p.dt, 0.005);
  EXPECT_EQ(p.stepper, Stepper::kWorldStep);
  EXPECT_EQ(p.gravity, 9.81);
  EXPECT_EQ(p.contact_soft_erp, 0.2);
  EXPECT_EQ(p.contact_soft_cfm, 1e-4);
  EXPECT_EQ(p.friction, 1.0);
  EXPECT_EQ(p.max_contacts, 4);
  EXPECT_EQ(p.torque_scale, 1.0);
  const WalkParams w = walk_params({});
  EXPECT_EQ(w.seconds, 10.0);
  EXPECT_EQ(w.control_every, 2);
  EXPECT_EQ(w.fall_height_fraction, 0.5);
  // a set field wins
  v1::PhysicsSpec friction;
  friction.set_friction(0.5);
  EXPECT_EQ(physics_params(friction).friction, 0.5);
  EXPECT_EQ(physics_params(friction).dt, 0.005);
}

struct BadCase {
  const char* name;
  std::function<void(v1::JobSpec&)> edit;
  std::string field;  // must appear in the message
  std::string limit;  // must appear in the message
};

class BadSpec : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadSpec, IsRejectedNamingFieldValueAndLimit) {
  v1::JobSpec s;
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
        BadCase{"population_1", [](v1::JobSpec& s) { s.mutable_es()->set_population(1); }, "es.population = 1",
                "[2, 16777216]"},
        BadCase{"population_huge", [](v1::JobSpec& s) { s.mutable_es()->set_population(1 << 25); },
                "es.population = 33554432", "[2, 16777216]"},
        BadCase{"offspring_negative", [](v1::JobSpec& s) { s.mutable_es()->set_offspring(-3); }, "es.offspring = -3",
                "[0, 16777216]"},
        BadCase{"crossover_above_1", [](v1::JobSpec& s) { s.mutable_es()->set_crossover_rate(1.5f); },
                "es.crossover_rate = 1.5", "[0, 1]"},
        BadCase{"crossover_nan", [](v1::JobSpec& s) { s.mutable_es()->set_crossover_rate(kNan); },
                "es.crossover_rate = nan", "[0, 1]"},
        BadCase{"mutation_negative", [](v1::JobSpec& s) { s.mutable_es()->set_mutation_rate(-0.1f); },
                "es.mutation_rate = -0.1", "[0, 1]"},
        BadCase{"elite_above_1", [](v1::JobSpec& s) { s.mutable_es()->set_elite_fraction(2.0f); },
                "es.elite_fraction = 2", "[0, 1]"},
        BadCase{"sigma_negative", [](v1::JobSpec& s) { s.mutable_es()->set_mutation_sigma(-1.0f); },
                "es.mutation_sigma = -1", "[0, 1e18]"},
        BadCase{"sigma_inf", [](v1::JobSpec& s) { s.mutable_es()->set_mutation_sigma(kInf); },
                "es.mutation_sigma = inf", "finite"},
        BadCase{"dimensions_0", [](v1::JobSpec& s) { s.set_dimensions(0); }, "dimensions = 0", "[1, 268435456]"},
        BadCase{"lower_nan", [](v1::JobSpec& s) { s.set_lower(kNan); }, "lower = nan", "finite"},
        BadCase{"upper_nan", [](v1::JobSpec& s) { s.set_upper(kNan); }, "upper = nan", "finite"},
        BadCase{"upper_inf", [](v1::JobSpec& s) { s.set_upper(kInf); }, "upper = inf", "finite"},
        BadCase{"lower_not_below_upper", [](v1::JobSpec& s) { s.set_lower(1.0f), s.set_upper(1.0f); }, "lower = 1",
                "below upper = 1"},
        BadCase{"init_sigma_zero", [](v1::JobSpec& s) { s.set_init_sigma(0.0f); }, "init_sigma = 0", "(0, 1e18]"},
        BadCase{"generations_0", [](v1::JobSpec& s) { s.mutable_budget()->set_generations(0); },
                "budget.generations = 0", "[1, 2147483647]"},
        BadCase{"target_nan", [](v1::JobSpec& s) { s.mutable_budget()->set_target_fitness(kNan); },
                "budget.target_fitness = nan", "finite"},
        BadCase{"max_seconds_0", [](v1::JobSpec& s) { s.mutable_budget()->set_max_seconds(0.0); },
                "budget.max_seconds = 0", "(0, 1e9]"},
        BadCase{"robot_file_garbage",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_robot_file("robot x\nbody"); },
                "walk.robot_file:", ": "},
        BadCase{"threads_negative", [](v1::JobSpec& s) { s.set_threads(-1); }, "threads = -1", "[0, 1024]"},
        BadCase{"task_unknown", [](v1::JobSpec& s) { s.set_task("griewank"); }, "task = \"griewank\"",
                "sphere, rastrigin, rosenbrock, ackley, walk"},
        BadCase{"walk_hidden_0", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_hidden(0); },
                "walk.hidden = 0", "[1, 8192]"},
        BadCase{"walk_seconds_negative",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_seconds(-1.0f); }, "walk.seconds = -1",
                "(0, 3600]"},
        BadCase{"walk_control_every_0",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_control_every(0); },
                "walk.control_every = 0", "[1, 1000]"},
        BadCase{"goal_trials_0", [](v1::JobSpec& s) { s.set_task("goal"), s.mutable_goal()->set_trials(0); },
                "goal.trials = 0", "[1, 64]"},
        BadCase{"goal_min_negative",
                [](v1::JobSpec& s) { s.set_task("goal"), s.mutable_goal()->set_min_distance(-1.0f); },
                "goal.min_distance = -1", "[0, 100]"},
        BadCase{"goal_max_below_min",
                [](v1::JobSpec& s) { s.set_task("goal"), s.mutable_goal()->set_max_distance(1.0f); },
                "goal.max_distance = 1", "at least goal.min_distance = 2"},
        BadCase{"walk_seconds_nan", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_seconds(kNan); },
                "walk.seconds = nan", "(0, 3600] s"},
        BadCase{"walk_seconds_huge", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_seconds(1e5f); },
                "walk.seconds = 100000", "(0, 3600] s"},
        BadCase{"walk_fall_fraction_negative",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_fall_height_fraction(-0.1f); },
                "walk.fall_height_fraction = -0.1", "[0, 1)"},
        BadCase{"walk_placement_unknown",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_placement("tpu"); },
                "walk.placement = \"tpu\" is not known", "one of auto, cpu, gpu"},
        BadCase{"walk_robot_not_builtin",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_robot("crab.robot"); },
                "walk.robot = \"crab.robot\" is not a built-in robot", "humanoid, quadruped, or send the text"},
        BadCase{"physics_dt_0", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_dt(0.0); },
                "physics.dt = 0 is out of range", "must be in (0, 0.02] s"},
        BadCase{"physics_dt_large", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_dt(0.05); },
                "physics.dt = 0.05", "(0, 0.02] s"},
        BadCase{"physics_dt_nan", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_dt(kNan); },
                "physics.dt = nan", "(0, 0.02] s"},
        BadCase{"physics_gravity_negative",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_gravity(-9.81); },
                "physics.gravity = -9.81", "[0, 100] m/s^2"},
        BadCase{"physics_world_erp",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_world_erp(1.5); },
                "physics.world_erp = 1.5", "[0, 1]"},
        BadCase{"physics_world_cfm",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_world_cfm(-1e-5); },
                "physics.world_cfm = -1e-05", "[0, 1]"},
        BadCase{"physics_stop_erp", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_stop_erp(2.0); },
                "physics.stop_erp = 2", "[0, 1]"},
        BadCase{"physics_stop_cfm", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_stop_cfm(3.0); },
                "physics.stop_cfm = 3", "[0, 1]"},
        BadCase{"physics_contact_soft_erp",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_contact_soft_erp(-0.1); },
                "physics.contact_soft_erp = -0.1", "[0, 1]"},
        BadCase{"physics_contact_soft_cfm",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_contact_soft_cfm(2.0); },
                "physics.contact_soft_cfm = 2", "[0, 1]"},
        BadCase{"physics_friction", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_friction(-1.0); },
                "physics.friction = -1", "[0, 100]"},
        BadCase{"physics_correcting_vel",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_contact_max_correcting_vel(0.0); },
                "physics.contact_max_correcting_vel = 0", "(0, 100] m/s"},
        BadCase{"physics_surface_layer",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_contact_surface_layer(0.1); },
                "physics.contact_surface_layer = 0.1", "[0, 0.05] m"},
        BadCase{"physics_max_contacts_0",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_max_contacts(0); },
                "physics.max_contacts = 0", "[1, 16]"},
        BadCase{"physics_max_contacts_17",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_max_contacts(17); },
                "physics.max_contacts = 17", "[1, 16]"},
        BadCase{"physics_torque_scale",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_torque_scale(-1.0); },
                "physics.torque_scale = -1", "[0, 10]"},
        BadCase{"physics_stepper",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_stepper("dantzig"); },
                "physics.stepper = \"dantzig\" is not known", "one of world-step, quick-step"},
        BadCase{"physics_quick_step_iterations",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_physics()->set_quick_step_iterations(20); },
                "physics.quick_step_iterations = 20", "[1, 8]"},
        BadCase{"name_too_long", [](v1::JobSpec& s) { s.set_name(std::string(129, 'n')); }, "name has 129 bytes",
                "at most 128"},
        BadCase{"label_key", [](v1::JobSpec& s) { (*s.mutable_labels())["Team"] = "x"; }, "labels key \"Team\"",
                "a-z 0-9 . _ - /"},
        // listings show the name and labels: control characters are refused, and shown escaped
        BadCase{"name_escape", [](v1::JobSpec& s) { s.set_name("a\x1b[2Jb"); },
                "name = \"a\\x1b[2Jb\" has a control character at byte 1", "must be printable text"},
        BadCase{"name_nul", [](v1::JobSpec& s) { s.set_name(std::string("a\0b", 3)); }, "name = \"a\\x00b\"",
                "control character at byte 1"},
        BadCase{"name_c1", [](v1::JobSpec& s) { s.set_name("a\xc2\x9b" "2J"); }, "name = \"a\\u009b2J\"",
                "control character at byte 1"},
        BadCase{"label_value_newline", [](v1::JobSpec& s) { (*s.mutable_labels())["team"] = "a\nb"; },
                "labels[\"team\"] = \"a\\nb\" has a control character at byte 1", "must be printable text"},
        // a value of any length is quoted cut short, with its length
        BadCase{"long_label_key", [](v1::JobSpec& s) { (*s.mutable_labels())[std::string(10000, 'K')] = "x"; },
                "labels key \"" + std::string(kMaxQuotedBytes, 'K') + "...\" (10000 bytes) is not valid",
                "a-z 0-9 . _ - /"},
        BadCase{"long_robot_name",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_robot(std::string(10000, 'r')); },
                "walk.robot = \"" + std::string(kMaxQuotedBytes, 'r') + "...\" (10000 bytes) is not a built-in robot",
                "must be one of"},
        BadCase{"long_task", [](v1::JobSpec& s) { s.set_task(std::string(10000, 't')); },
                "task = \"" + std::string(kMaxQuotedBytes, 't') + "...\" (10000 bytes) is not known", "one of"},
        BadCase{"walk_fall_fraction_1",
                [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_walk()->set_fall_height_fraction(1.0f); },
                "walk.fall_height_fraction = 1", "[0, 1)"}),
    [](const auto& info) { return std::string(info.param.name); });

void openai_job(v1::JobSpec& s) { s.mutable_es()->set_strategy("openai-es"); }
void pgpe_job(v1::JobSpec& s) { s.mutable_es()->set_strategy("pgpe"); }

INSTANTIATE_TEST_SUITE_P(
    Strategies, BadSpec,
    ::testing::Values(
        BadCase{"strategy_unknown", [](v1::JobSpec& s) { s.mutable_es()->set_strategy("cma-es"); },
                "es.strategy = \"cma-es\" is not known", "one of ga, openai-es, pgpe"},
        BadCase{"odd_population", [](v1::JobSpec& s) { openai_job(s), s.mutable_es()->set_population(7); },
                "es.population = 7 is odd", "evaluates mirrored pairs of samples, so it must be even"},
        BadCase{"openai_field_on_a_pgpe_job",
                [](v1::JobSpec& s) { pgpe_job(s), s.mutable_es()->mutable_openai()->set_sigma(0.1f); },
                "es.openai.sigma = 0.1 applies to es.strategy \"openai-es\" only", "this job's is \"pgpe\""},
        BadCase{"pgpe_field_on_a_ga_job", [](v1::JobSpec& s) { s.mutable_es()->mutable_pgpe()->set_momentum(0.5f); },
                "es.pgpe.momentum = 0.5 applies to es.strategy \"pgpe\" only", "this job's is \"ga\""},
        BadCase{"ga_field_on_an_openai_job",
                [](v1::JobSpec& s) { openai_job(s), s.mutable_es()->set_mutation_rate(0.1f); },
                "es.mutation_rate = 0.1 applies to es.strategy \"ga\" only", "this job's is \"openai-es\""},
        BadCase{"walk_field_on_an_analytic_job", [](v1::JobSpec& s) { s.mutable_walk()->set_hidden(8); },
                "walk.hidden = 8 applies to task \"walk\" or \"goal\" only", "this job's is \"sphere\" (the default)"},
        BadCase{"physics_field_on_an_analytic_job",
                [](v1::JobSpec& s) { s.set_task("ackley"), s.mutable_physics()->set_dt(0.01); },
                "physics.dt = 0.01 applies to task \"walk\" or \"goal\" only", "this job's is \"ackley\""},
        BadCase{"goal_field_on_a_walk_job", [](v1::JobSpec& s) { s.set_task("walk"), s.mutable_goal()->set_trials(3); },
                "goal.trials = 3 applies to task \"goal\" only", "this job's is \"walk\""},
        BadCase{"dimensions_on_a_goal_job", [](v1::JobSpec& s) { s.set_task("goal"), s.set_dimensions(10); },
                "dimensions = 10 applies to task \"sphere\", \"rastrigin\", \"rosenbrock\" or \"ackley\" only",
                "this job's is \"goal\""},
        BadCase{"openai_sigma_0", [](v1::JobSpec& s) { openai_job(s), s.mutable_es()->mutable_openai()->set_sigma(0); },
                "es.openai.sigma = 0", "(0, 1e18]"},
        BadCase{"openai_beta1_1",
                [](v1::JobSpec& s) { openai_job(s), s.mutable_es()->mutable_openai()->set_beta1(1.0f); },
                "es.openai.beta1 = 1", "[0, 1)"},
        BadCase{"openai_learning_rate_inf",
                [](v1::JobSpec& s) { openai_job(s), s.mutable_es()->mutable_openai()->set_learning_rate(kInf); },
                "es.openai.learning_rate = inf", "finite"},
        BadCase{"pgpe_max_speed_negative",
                [](v1::JobSpec& s) { pgpe_job(s), s.mutable_es()->mutable_pgpe()->set_max_speed(-1.0f); },
                "es.pgpe.max_speed = -1", "(0, 1e18]"},
        BadCase{"pgpe_stdev_max_change_1",
                [](v1::JobSpec& s) { pgpe_job(s), s.mutable_es()->mutable_pgpe()->set_stdev_max_change(1.0f); },
                "es.pgpe.stdev_max_change = 1", "[0, 1)"},
        BadCase{"pgpe_derived_stdev_init_too_large",
                [](v1::JobSpec& s) { pgpe_job(s), s.mutable_es()->mutable_pgpe()->set_max_speed(1e18f); },
                "es.pgpe.stdev_init = ", "in (0, 1e18] (unset, it is 15 * max_speed / sqrt(L))"}),
    [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace evo
