#include "sim/episode.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "control/elman.hpp"
#include "physics_fixture.hpp"

namespace evo::sim {
namespace {

using testing::episode_of;
using testing::random_genomes;
using testing::walk_episode;

constexpr int kHidden = 4;

ElmanShape shape_for(const RobotModel& m) { return {m.sensor_count(), kHidden, m.actuator_count()}; }

// the shared physics fixture, with a controller shaped for the humanoid
class EpisodeTest : public testing::PhysicsTest {
 protected:
  const ElmanShape net_ = shape_for(humanoid_);
};

// a zero genome gives zero actions: the humanoid stands still for the whole episode
TEST_F(EpisodeTest, ZeroGenomeStandsForTheWholeEpisode) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  const std::vector<float> g(static_cast<std::size_t>(net_.genome_length()), 0.0f);
  const WalkParams p = episode_of(2.0);
  auto r = walk_episode(*w, net_, g.data(), p);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_FALSE(r->fell);
  EXPECT_FALSE(r->blew_up);
  EXPECT_TRUE(std::isfinite(r->fitness));
  EXPECT_LT(std::abs(r->distance), 0.02);
  EXPECT_EQ(r->fitness, static_cast<float>(r->distance));
  EXPECT_EQ(r->steps, 400);  // 2 s / 0.005 s
  EXPECT_DOUBLE_EQ(r->seconds, 2.0);
  std::cout << "zero genome: distance " << r->distance << " m\n";
}

// output biases driving every joint hard to one side topple the humanoid before the time limit
TEST_F(EpisodeTest, HardBiasedLegsFallAndEndTheEpisodeEarly) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  std::vector<float> g(static_cast<std::size_t>(net_.genome_length()), 0.0f);
  for (int o = 0; o < net_.outputs; ++o) g[static_cast<std::size_t>(net_.output_offset(o) + net_.hidden)] = 3.0f;
  const WalkParams p = episode_of(5.0);
  auto r = walk_episode(*w, net_, g.data(), p);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(r->fell);
  EXPECT_FALSE(r->blew_up);
  EXPECT_LT(r->steps, 1000);
  EXPECT_DOUBLE_EQ(r->seconds, static_cast<double>(r->steps) * 0.005);
  EXPECT_LT(w->torso_position().z, 0.5 * 2.1);
  EXPECT_TRUE(std::isfinite(r->fitness));
  EXPECT_EQ(r->fitness, static_cast<float>(r->distance));
  std::cout << "biased genome: fell after " << r->seconds << " s, distance " << r->distance << " m\n";
}

// Position actuation: a zero controller asks every joint for the initial pose and so holds the humanoid up
// from every perturbed start, those that topple it under velocity actuation included, where zero keeps each
// joint where the perturbation left it.
TEST_F(EpisodeTest, PositionActuationHoldsTheInitialPoseFromPerturbedStartsThatVelocityActuationFallsFrom) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  const std::vector<float> g(static_cast<std::size_t>(net_.genome_length()), 0.0f);
  const StartNoise noise{.joint_angle = 0.05, .joint_speed = 0.1, .push_speed = 0.0, .push_at = 0.0};  // the presets'

  WalkParams p = episode_of(10.0);
  p.fitness = WalkFitness::kWalking;  // a fall is leaving the walking check's upright bounds
  int velocity_falls = 0;
  for (int start = 0; start < 8; ++start) {
    const EpisodeStart s = draw_start(noise, w->dof(), 0.005, 1, 0, start);
    p.actuation = Actuation::kVelocity;
    auto held = walk_episode(*w, net_, g.data(), p, &s);
    ASSERT_TRUE(held) << held.status().message();
    velocity_falls += held->fell;
    std::cout << "start " << start << ": velocity " << (held->fell ? "fell after " : "stood ") << held->seconds
              << " s\n";
    p.actuation = Actuation::kPosition;
    auto servoed = walk_episode(*w, net_, g.data(), p, &s);
    ASSERT_TRUE(servoed) << servoed.status().message();
    EXPECT_FALSE(servoed->fell) << "start " << start << ": fell after " << servoed->seconds << " s";
    EXPECT_GT(servoed->gait.min_height_fraction, 0.95) << "start " << start;
  }
  EXPECT_GE(velocity_falls, 1);  // of 8: the starts matter (two of them fell when this was written)
}

// Position actuation turns a joint to the angle its action names, between the joint's limits: +1 the upper
// limit, -1 the lower, 0 the initial angle.
TEST_F(EpisodeTest, PositionTargetsAreTheJointLimitsScaledByTheAction) {
  // the quadruped's hips, limits [-1, 1] rad, fast enough to reach a target in the time given
  auto w = RobotWorld::create(quadruped_, physics_params({}));
  ASSERT_TRUE(w);
  const SensorLayout layout = quadruped_.sensor_layout();
  std::vector<float> sensors(static_cast<std::size_t>(quadruped_.sensor_count()));
  for (const float a : {0.5f, -0.25f, 0.0f}) {
    w->reset();
    const std::vector<float> actions(static_cast<std::size_t>(w->dof()), a);
    for (int step = 0; step < 200; ++step) {  // 1 s
      ASSERT_TRUE(w->apply_position_targets(actions, 10.0).is_ok());
      ASSERT_TRUE(w->step().is_ok());
    }
    ASSERT_TRUE(w->read_sensors(sensors).is_ok());
    for (int d = 0; d < 4; ++d) {  // the hips come first
      EXPECT_NEAR(sensors[static_cast<std::size_t>(layout.angles + d)], a, 0.05) << "action " << a << ", DOF " << d;
    }
  }
  EXPECT_EQ(w->apply_position_targets(std::vector<float>(3, 0.0f), 10.0).code(), StatusCode::kInvalidArgument);
}

// a world poisoned mid-episode (a push of NaN velocity) ends it with NaN fitness, no crash
TEST_F(EpisodeTest, BlowUpGivesNanFitness) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  const std::vector<float> g = random_genomes(net_, 1, 0.5f, 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EpisodeStart kick;
  kick.push_step = 10;
  kick.push = {nan, 0.0, 0.0};
  auto r = walk_episode(*w, net_, g.data(), episode_of(1.0), &kick);
  ASSERT_TRUE(r) << r.status().message();
  EXPECT_TRUE(r->blew_up);
  EXPECT_FALSE(r->fell);
  EXPECT_TRUE(std::isnan(r->fitness));
  EXPECT_EQ(r->steps, 10);
  // the same world runs a clean episode afterwards
  auto clean = walk_episode(*w, net_, g.data(), episode_of(0.5));
  ASSERT_TRUE(clean);
  EXPECT_FALSE(clean->blew_up);
  EXPECT_TRUE(std::isfinite(clean->fitness));
}

// a network that does not fit the robot is refused, naming the sizes
TEST_F(EpisodeTest, MismatchedShapeIsRefusedNamingInputsAndOutputs) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  const std::vector<float> g(4096, 0.0f);
  struct Case {
    ElmanShape net;
    std::string want;
  };
  const int s = net_.inputs;
  const int a = net_.outputs;
  for (const Case& c : {Case{{s - 1, kHidden, a}, "inputs = " + std::to_string(s - 1)},
                        Case{{s + 3, kHidden, a}, "inputs = " + std::to_string(s + 3)},
                        Case{{s, kHidden, a + 1}, "outputs = " + std::to_string(a + 1)}}) {
    auto r = walk_episode(*w, c.net, g.data(), episode_of(0.1));
    ASSERT_FALSE(r);
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(c.want), std::string::npos) << r.status().message();
    // the robot's count is named too
    const std::string have = c.net.outputs != a ? std::to_string(a) + " actuators" : std::to_string(s) + " sensors";
    EXPECT_NE(r.status().message().find(have), std::string::npos) << r.status().message();
    EXPECT_NE(check_controller(humanoid_, c.net).message().find(have), std::string::npos);
  }
}

// the goal sensors point at the destination in the torso's frame: ahead, to the left, behind
TEST_F(EpisodeTest, GoalSensorsPointAtTheDestinationInTheTorsosFrame) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  w->reset();
  const Vec3 t = w->torso_position();
  float s[kGoalSensors];
  goal_sensors(*w, t.x + 3.0, t.y, s);
  EXPECT_NEAR(s[0], 1.0f, 1e-6f);
  EXPECT_NEAR(s[1], 0.0f, 1e-6f);
  EXPECT_NEAR(s[2], 3.0f, 1e-6f);
  goal_sensors(*w, t.x, t.y + 4.0, s);
  EXPECT_NEAR(s[0], 0.0f, 1e-6f);
  EXPECT_NEAR(s[1], 1.0f, 1e-6f);
  EXPECT_NEAR(s[2], 4.0f, 1e-6f);
  goal_sensors(*w, t.x - 3.0, t.y - 4.0, s);
  EXPECT_NEAR(s[0], -0.6f, 1e-6f);
  EXPECT_NEAR(s[1], -0.8f, 1e-6f);
  EXPECT_NEAR(s[2], 5.0f, 1e-6f);
}

}  // namespace
}  // namespace evo::sim
