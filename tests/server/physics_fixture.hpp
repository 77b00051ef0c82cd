// What the physics tests share: the robots compiled into every binary, and a fixture
// that gives each test a thread with ODE ready and fails on ODE messages it did not expect.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "evo/elman.hpp"

#include "evo/robot.hpp"
#include "evo/robot_task.hpp"
#include "sim/episode.hpp"
#include "sim/physics_threads.hpp"
#include "sim/world.hpp"

namespace evo::testing {

// The built-in robot `name` (humanoid, quadruped); fails the test if it does not parse.
inline RobotModel shipped_robot(std::string_view name) {
  auto m = builtin_robot(name);
  EXPECT_TRUE(m) << m.status().message();
  return m ? *m : RobotModel{};
}

// The default episode (a job's walk with its defaults), `seconds` long.
inline WalkParams episode_of(double seconds) {
  WalkParams walk = walk_params({});
  walk.seconds = seconds;
  return walk;
}

// One episode of `walk` from `start` (null: the initial pose), toward `destination` (null: the walk task).
inline Expected<sim::EpisodeResult> walk_episode(sim::RobotWorld& world, const ElmanShape& net, const float* genome,
                                                 const WalkParams& walk, const sim::EpisodeStart* start = nullptr,
                                                 const Destination* destination = nullptr) {
  sim::EpisodeScratch scratch;
  sim::EpisodeSetup setup;
  setup.walk = &walk;
  setup.start = start;
  setup.destination = destination;
  return sim::run_walk_episode(world, net, genome, setup, scratch);
}

// `n` genomes of uniform weights in [-scale, scale], one row each, from a fixed seed
inline std::vector<float> random_genomes(const ElmanShape& net, int n, float scale, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  std::vector<float> g(static_cast<std::size_t>(net.genome_length() * n));
  for (float& x : g) x = u(rng);
  return g;
}

// Two evaluations ran the same episodes: the same counts of episodes, falls, blow-ups and steps.
inline void expect_same_episode_stats(const sim::EpisodeStats& got, const sim::EpisodeStats& want,
                                      const std::string& where) {
  EXPECT_EQ(got.episodes, want.episodes) << where;
  EXPECT_EQ(got.falls, want.falls) << where;
  EXPECT_EQ(got.blow_ups, want.blow_ups) << where;
  EXPECT_EQ(got.steps, want.steps) << where;
}

// ODE initialised, this thread's ThreadPhysics, and the humanoid; a test that provokes ODE
// messages on purpose sets expected_messages_.
class PhysicsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(sim::init_ode_process().is_ok());
    physics_.emplace();
    ASSERT_TRUE(physics_->status().is_ok()) << physics_->status().message();
    messages_at_start_ = sim::ode_message_count();
  }
  void TearDown() override {
    EXPECT_EQ(sim::ode_message_count() - messages_at_start_, expected_messages_) << "last: " << sim::last_ode_message();
  }

  std::optional<sim::ThreadPhysics> physics_;  // after init_ode_process()
  std::int64_t messages_at_start_ = 0;
  std::int64_t expected_messages_ = 0;
  const RobotModel humanoid_ = shipped_robot("humanoid");
  const RobotModel quadruped_ = shipped_robot("quadruped");
};

}  // namespace evo::testing
