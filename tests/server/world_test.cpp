#include "sim/world.hpp"
#include "physics_fixture.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace evo::sim {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// bit equality of doubles (NaN-safe, -0 != +0): what "deterministic" means here
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const Vec3& a, const Vec3& b) {
  return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z);
}

bool same_bits(const BodyState& a, const BodyState& b) {
  return same_bits(a.position, b.position) && same_bits(a.orientation.w, b.orientation.w) &&
         same_bits(a.orientation.x, b.orientation.x) && same_bits(a.orientation.y, b.orientation.y) &&
         same_bits(a.orientation.z, b.orientation.z) && same_bits(a.linear_velocity, b.linear_velocity) &&
         same_bits(a.angular_velocity, b.angular_velocity);
}

std::vector<BodyState> all_states(const RobotWorld& w) {
  std::vector<BodyState> s;
  for (int i = 0; i < w.body_count(); ++i) s.push_back(w.body_state(i));
  return s;
}

bool same_bits(const std::vector<BodyState>& a, const std::vector<BodyState>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!same_bits(a[i], b[i])) return false;
  }
  return true;
}

// a gait-like command: one sinusoid per DOF, each with its own frequency and phase
void sinusoid_actions(std::int64_t step, double dt, std::vector<float>& a) {
  const double t = static_cast<double>(step) * dt;
  for (std::size_t k = 0; k < a.size(); ++k) {
    a[k] = static_cast<float>(0.8 * std::sin(2.0 * M_PI * (0.5 + 0.1 * static_cast<double>(k)) * t + 0.7 * k));
  }
}

// the world z of the lowest point of a body's shape in its current pose
double lowest_now(const RobotWorld& w, const RobotModel& m, int body) {
  Body b = m.bodies[body];
  const BodyState s = w.body_state(body);
  b.position = s.position;
  b.orientation = s.orientation;
  return lowest_point(b);
}

// the rotation matrix (row-major) of a unit quaternion
void rotation_of(const Quat& q, double r[9]) {
  r[0] = 1 - 2 * (q.y * q.y + q.z * q.z);
  r[1] = 2 * (q.x * q.y - q.w * q.z);
  r[2] = 2 * (q.x * q.z + q.w * q.y);
  r[3] = 2 * (q.x * q.y + q.w * q.z);
  r[4] = 1 - 2 * (q.x * q.x + q.z * q.z);
  r[5] = 2 * (q.y * q.z - q.w * q.x);
  r[6] = 2 * (q.x * q.z - q.w * q.y);
  r[7] = 2 * (q.y * q.z + q.w * q.x);
  r[8] = 1 - 2 * (q.x * q.x + q.y * q.y);
}

// runs `steps` steps of the sinusoid gait from the world's current state
// `steps` physics steps under sinusoid actions; usable on any thread
Status step_sinusoids(RobotWorld& w, int steps) {
  std::vector<float> a(static_cast<std::size_t>(w.dof()));
  for (int i = 0; i < steps; ++i) {
    sinusoid_actions(w.step_count(), w.params().dt, a);
    EVO_RETURN_IF_ERROR(w.apply_actions(a));
    EVO_RETURN_IF_ERROR(w.step());
  }
  return Status::ok();
}

void run_sinusoids(RobotWorld& w, int steps) {
  const Status s = step_sinusoids(w, steps);
  ASSERT_TRUE(s.is_ok()) << s.message();
}

using WorldTest = testing::PhysicsTest;

// 1. the world has the model's structure and mass
TEST_F(WorldTest, HumanoidWorldHasTheModelsBodiesJointsDofsAndMass) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w) << w.status().message();
  EXPECT_EQ(w->body_count(), 12);
  EXPECT_EQ(w->joint_count(), 11);
  EXPECT_EQ(w->dof(), 15);
  EXPECT_DOUBLE_EQ(w->total_mass(), humanoid_.total_mass());
  EXPECT_EQ(w->step_count(), 0);
  EXPECT_EQ(w->ode_messages(), 0);
  EXPECT_TRUE(w->finite());
  // the initial pose is the model's
  for (int i = 0; i < w->body_count(); ++i) {
    EXPECT_TRUE(same_bits(w->body_state(i).position, humanoid_.bodies[i].position)) << humanoid_.bodies[i].name;
  }

  const RobotModel quadruped = testing::shipped_robot("quadruped");
  auto q = RobotWorld::create(quadruped, physics_params({}));
  ASSERT_TRUE(q) << q.status().message();
  EXPECT_EQ(q->body_count(), 9);
  EXPECT_EQ(q->joint_count(), 8);
  EXPECT_EQ(q->dof(), 8);
  EXPECT_DOUBLE_EQ(q->total_mass(), quadruped.total_mass());
}

// capsules lie along their body-frame axis, in the geometry and in the mass
TEST_F(WorldTest, CapsulesLieAlongTheirAxis) {
  auto logs = parse_robot(
      "robot logs\n"
      "body log_x capsule radius 0.1 length 1.0 axis x mass 5 at 0 0 0.1\n"
      "body log_y capsule radius 0.1 length 1.0 axis y mass 5 at 0 2 0.1\n"
      "joint j hinge log_x log_y anchor 0 1 0.1 axis 0 0 1 limits -1 1 torque 1\n",
      "logs.robot");
  ASSERT_TRUE(logs) << logs.status().message();
  auto w = RobotWorld::create(*logs, physics_params({}));
  ASSERT_TRUE(w) << w.status().message();
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(w->step().is_ok());
  for (int b = 0; b < 2; ++b) {
    // resting on its side at the radius (a capsule standing on end would be pushed up to 0.6 m)
    EXPECT_NEAR(w->body_state(b).position.z, 0.1, 0.002) << logs->bodies[b].name;
    EXPECT_LT(w->max_linear_speed(), 1e-3);
  }
  // the mass lies along the axis too: spinning about the axis needs far less energy than tumbling
  w->reset();
  w->set_body_velocity(0, {}, {1.0, 0.0, 0.0});
  const double about_axis = w->total_energy();
  w->reset();
  w->set_body_velocity(0, {}, {0.0, 0.0, 1.0});
  const double across = w->total_energy();
  EXPECT_GT(across - about_axis, 0.1);
}

// 2. with no motor torque the humanoid collapses, and the simulation stays physical on the way down
TEST_F(WorldTest, PassiveHumanoidFallsWithoutExploding) {
  constexpr double kMinDrop = 1.0;       // m the torso must drop within 3 s (measured: 1.98 m, 2.1 -> 0.12)
  constexpr double kMaxSpeed = 20.0;     // m/s (measured: 7.6 m/s at the impact; free fall from 2.8 m is 7.4)
  constexpr double kEnergyMargin = 0.5;  // J above the initial total energy (measured: it never rises above it)
  PhysicsParams p = physics_params({});
  p.torque_scale = 0.0;
  auto w = RobotWorld::create(humanoid_, p);
  ASSERT_TRUE(w) << w.status().message();
  const double z0 = w->torso_position().z;
  const double e0 = w->total_energy();
  double lowest = z0;
  double fastest = 0.0;
  double highest_energy = -1e300;
  for (int i = 0; i < 600; ++i) {
    ASSERT_TRUE(w->step().is_ok());
    ASSERT_TRUE(w->finite()) << "step " << i;
    lowest = std::min(lowest, w->torso_position().z);
    fastest = std::max(fastest, w->max_linear_speed());
    highest_energy = std::max(highest_energy, w->total_energy());
  }
  EXPECT_GE(z0 - lowest, kMinDrop);
  EXPECT_LT(fastest, kMaxSpeed);
  EXPECT_LE(highest_energy, e0 + kEnergyMargin) << "initial " << e0;
  // it comes to rest lying down, not still falling
  EXPECT_LT(w->max_linear_speed(), 0.05);
  EXPECT_LT(w->torso_position().z, 0.5);
  EXPECT_EQ(w->ode_messages(), 0);
}

// 3. zero actions hold every joint (velocity motors at target 0): the humanoid stands for 10 s, also
// after a push, with its feet planted
TEST_F(WorldTest, ZeroActionHumanoidStandsTenSecondsWithFeetPlanted) {
  constexpr double kMaxSlide = 0.02;         // m of horizontal foot travel (measured: 0.03 mm still, 0.5 mm pushed)
  constexpr double kMaxPenetration = 0.005;  // m below z = 0 (measured: 1.3-1.5 mm: the 1 mm surface layer + 0.3 mm)
  constexpr double kMinTorsoZ = 2.0;         // m (initial 2.1; measured: 2.0987 at the lowest)
  const std::vector<Vec3> pushes = {{0.0, 0.0, 0.0}, {0.5, 0.0, 0.0}, {-0.5, 0.0, 0.0}, {0.0, 0.5, 0.0}};
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w) << w.status().message();
  const std::vector<float> zero(humanoid_.actuator_count(), 0.0f);
  std::vector<float> s(humanoid_.sensor_count());
  const SensorLayout l = humanoid_.sensor_layout();
  for (const Vec3& push : pushes) {
    SCOPED_TRACE("torso pushed at (" + std::to_string(push.x) + ", " + std::to_string(push.y) + ") m/s");
    w->reset();
    w->set_body_velocity(humanoid_.torso, push, {});
    double slide = 0.0;
    double deepest = 0.0;
    double lowest_torso = 1e300;
    for (int i = 0; i < 2000; ++i) {
      ASSERT_TRUE(w->apply_actions(zero).is_ok());
      ASSERT_TRUE(w->step().is_ok());
      for (int f : humanoid_.feet) {
        const Vec3 p = w->body_state(f).position;
        const Vec3 p0 = humanoid_.bodies[f].position;
        slide = std::max(slide, std::hypot(p.x - p0.x, p.y - p0.y));
        deepest = std::min(deepest, lowest_now(*w, humanoid_, f));
      }
      lowest_torso = std::min(lowest_torso, w->torso_position().z);
    }
    EXPECT_DOUBLE_EQ(w->time(), 10.0);
    EXPECT_LT(slide, kMaxSlide);
    EXPECT_GT(deepest, -kMaxPenetration);
    EXPECT_GT(lowest_torso, kMinTorsoZ);
    // still upright and at rest, both feet down
    ASSERT_TRUE(w->read_sensors(s).is_ok());
    EXPECT_NEAR(s[l.gravity + 2], -1.0f, 1e-3f);
    EXPECT_LT(w->max_linear_speed(), 1e-3);
    EXPECT_EQ(s[l.contacts + 0], 1.0f);
    EXPECT_EQ(s[l.contacts + 1], 1.0f);
  }
  EXPECT_EQ(w->ode_messages(), 0);
}

// 4. full-speed actions into the stops never carry a joint far past its limits, and the stops hold
TEST_F(WorldTest, JointLimitsHoldUnderMaxActions) {
  // ODE's stops act only once a joint has crossed them, so a joint overshoots by its rate times one
  // step: up to 10 rad/s x 5 ms = 0.05 rad from the motors, and more when the fall slams a limb
  // (measured worst: 0.114 rad, the neck at 23 rad/s as the robot hits the ground; 0.069 rad in zero g)
  constexpr double kToleranceFalling = 0.15;     // rad
  constexpr double kToleranceWeightless = 0.08;  // rad
  constexpr double kHeld = 0.005;                // rad from its stop that every joint rests at after a second's push
  const int n = humanoid_.dof();
  std::vector<double> lo;
  std::vector<double> hi;
  for (const Joint& j : humanoid_.joints) {
    for (const JointDof& d : j.dofs) {
      lo.push_back(d.lo);
      hi.push_back(d.hi);
    }
  }
  const SensorLayout l = humanoid_.sensor_layout();
  std::vector<float> a(n);
  std::vector<float> s(humanoid_.sensor_count());
  // with gravity the robot flails and falls; without it every joint can reach both stops
  for (const double gravity : {9.81, 0.0}) {
    SCOPED_TRACE("gravity " + std::to_string(gravity));
    const double tolerance = gravity > 0.0 ? kToleranceFalling : kToleranceWeightless;
    PhysicsParams p = physics_params({});
    p.gravity = gravity;
    auto w = RobotWorld::create(humanoid_, p);
    ASSERT_TRUE(w) << w.status().message();
    for (int i = 0; i < 2000; ++i) {
      // +1, then -1, on every motor, switching each second
      const bool up = (i / 200) % 2 == 0;
      std::fill(a.begin(), a.end(), up ? 1.0f : -1.0f);
      ASSERT_TRUE(w->apply_actions(a).is_ok());
      ASSERT_TRUE(w->step().is_ok());
      ASSERT_TRUE(w->read_sensors(s).is_ok());
      for (int k = 0; k < n; ++k) {
        const double angle = s[l.angles + k];
        ASSERT_GE(angle, lo[k] - tolerance) << "dof " << k << " step " << i;
        ASSERT_LE(angle, hi[k] + tolerance) << "dof " << k << " step " << i;
        // at the end of each push, weightless, every joint rests at the stop it was pushed to
        if (gravity == 0.0 && i % 200 == 199) {
          EXPECT_NEAR(angle, up ? hi[k] : lo[k], kHeld) << "dof " << k << " step " << i;
        }
      }
    }
    ASSERT_TRUE(w->finite());
  }
}

// 5. the sensor vector has the documented layout and values
TEST_F(WorldTest, SensorsFollowTheLayout) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w) << w.status().message();
  const SensorLayout l = humanoid_.sensor_layout();
  ASSERT_EQ(l.count, humanoid_.sensor_count());
  ASSERT_EQ(l.count, 39);
  std::vector<float> s(l.count, -7.0f);

  // wrong sizes are refused, naming both
  std::vector<float> short_buffer(l.count - 1);
  const Status bad = w->read_sensors(short_buffer);
  EXPECT_EQ(bad.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("38 floats given, the robot has 39 sensors"), std::string::npos) << bad.message();
  const std::vector<float> long_actions(16);
  EXPECT_EQ(w->apply_actions(long_actions).code(), StatusCode::kInvalidArgument);

  // at reset: every angle and rate 0, upright, the initial torso height, both feet on the ground
  ASSERT_TRUE(w->read_sensors(s).is_ok());
  for (int k = 0; k < humanoid_.dof(); ++k) {
    EXPECT_NEAR(s[l.angles + k], 0.0f, 1e-12f) << "angle " << k;  // universal angle 2 reads 2.2e-16
    EXPECT_EQ(s[l.rates + k], 0.0f) << "rate " << k;
  }
  EXPECT_EQ(s[l.gravity + 0], 0.0f);
  EXPECT_EQ(s[l.gravity + 1], 0.0f);
  EXPECT_EQ(s[l.gravity + 2], -1.0f);
  for (int k = 0; k < 3; ++k) EXPECT_EQ(s[l.gyro + k], 0.0f);
  EXPECT_EQ(s[l.height], static_cast<float>(humanoid_.bodies[humanoid_.torso].position.z));
  EXPECT_EQ(s[l.contacts + 0], 1.0f);
  EXPECT_EQ(s[l.contacts + 1], 1.0f);

  // settled: still upright at the initial height less the contacts' give, feet down
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(w->step().is_ok());
  ASSERT_TRUE(w->read_sensors(s).is_ok());
  EXPECT_NEAR(s[l.gravity + 0], 0.0f, 1e-3f);
  EXPECT_NEAR(s[l.gravity + 1], 0.0f, 1e-3f);
  EXPECT_NEAR(s[l.gravity + 2], -1.0f, 1e-6f);
  EXPECT_NEAR(s[l.height], humanoid_.bodies[humanoid_.torso].position.z, 0.002);
  EXPECT_EQ(s[l.height], static_cast<float>(w->torso_position().z));
  EXPECT_EQ(s[l.contacts + 0], 1.0f);
  EXPECT_EQ(s[l.contacts + 1], 1.0f);

  // falling passively the torso tilts: gravity and gyro are the world's vectors in the torso frame (R^T v)
  PhysicsParams passive = physics_params({});
  passive.torque_scale = 0.0;
  auto f = RobotWorld::create(humanoid_, passive);
  ASSERT_TRUE(f) << f.status().message();
  bool checked_tilted = false;
  for (int i = 0; i < 400; ++i) {
    ASSERT_TRUE(f->step().is_ok());
    ASSERT_TRUE(f->read_sensors(s).is_ok());
    const BodyState t = f->body_state(humanoid_.torso);
    double r[9];
    rotation_of(t.orientation, r);
    for (int k = 0; k < 3; ++k) {
      const double g_body = -r[6 + k];  // (R^T (0, 0, -1))_k
      const double w_body =
          r[0 + k] * t.angular_velocity.x + r[3 + k] * t.angular_velocity.y + r[6 + k] * t.angular_velocity.z;
      ASSERT_NEAR(s[l.gravity + k], g_body, 1e-6) << "step " << i;
      ASSERT_NEAR(s[l.gyro + k], w_body, 1e-5 * (1.0 + std::fabs(w_body))) << "step " << i;
    }
    EXPECT_EQ(s[l.height], static_cast<float>(t.position.z));
    // the frames differ: the torso is well tilted and turning
    if (std::fabs(s[l.gravity + 2]) < 0.9f && std::fabs(t.angular_velocity.y) > 0.5) checked_tilted = true;
  }
  EXPECT_TRUE(checked_tilted) << "the passive fall never tilted the torso enough to tell the frames apart";
}

// 5b. a positive angle turns the child about the axis by the right-hand rule, relative to the parent
TEST_F(WorldTest, JointAnglesMeasureTheChildAgainstTheParent) {
  PhysicsParams p = physics_params({});
  p.gravity = 0.0;
  const SensorLayout l = humanoid_.sensor_layout();
  std::vector<float> s(humanoid_.sensor_count());
  for (const Joint& j : humanoid_.joints) {
    for (std::size_t k = 0; k < j.dofs.size(); ++k) {
      SCOPED_TRACE(j.name + " axis " + std::to_string(k + 1));
      auto w = RobotWorld::create(humanoid_, p);
      ASSERT_TRUE(w) << w.status().message();
      std::vector<float> a(humanoid_.actuator_count(), 0.0f);
      const int dof = j.first_dof + static_cast<int>(k);
      // drive towards the wider side of the range, never reaching the stop in 0.05 s
      a[dof] = j.dofs[k].hi >= -j.dofs[k].lo ? 0.3f : -0.3f;
      ASSERT_TRUE(w->apply_actions(a).is_ok());
      // weightless and drifting up off the ground, so that no contact holds a limb back
      for (int b = 0; b < w->body_count(); ++b) w->set_body_velocity(b, {0.0, 0.0, 1.0}, {});
      for (int i = 0; i < 10; ++i) ASSERT_TRUE(w->step().is_ok());
      ASSERT_TRUE(w->read_sensors(s).is_ok());
      // the child's rotation relative to the parent, q_rel = conj(q_parent) q_child (both frames start world-aligned)
      const Quat qp = w->body_state(j.parent).orientation;
      const Quat qc = w->body_state(j.child).orientation;
      const double pw = qp.w, px = -qp.x, py = -qp.y, pz = -qp.z;
      const double rw = pw * qc.w - px * qc.x - py * qc.y - pz * qc.z;
      const double rx = pw * qc.x + px * qc.w + py * qc.z - pz * qc.y;
      const double ry = pw * qc.y - px * qc.z + py * qc.w + pz * qc.x;
      const double rz = pw * qc.z + px * qc.y - py * qc.x + pz * qc.w;
      const Vec3 axis = j.dofs[k].axis;
      const double about_axis = 2.0 * std::atan2(rx * axis.x + ry * axis.y + rz * axis.z, rw);
      EXPECT_GT(std::fabs(s[l.angles + dof]), 0.02);
      EXPECT_NEAR(s[l.angles + dof], about_axis, 1e-4);
      EXPECT_GT(s[l.angles + dof] * a[dof], 0.0f) << "the angle moved against the action";
      EXPECT_GT(s[l.rates + dof] * a[dof], 0.0f) << "the rate has the wrong sign";
    }
  }
}

// 6. the same model, params and actions give the same bits, on one thread or several at once
TEST_F(WorldTest, SameActionsGiveBitIdenticalStates) {
  auto a = RobotWorld::create(humanoid_, physics_params({}));
  auto b = RobotWorld::create(humanoid_, physics_params({}));
  auto other = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(a && b && other);
  run_sinusoids(*a, 2000);
  // b's steps interleave with another world's, on the same thread and threading implementation
  std::vector<float> full(humanoid_.actuator_count(), 1.0f);
  ASSERT_TRUE(other->apply_actions(full).is_ok());
  for (int i = 0; i < 2000; ++i) {
    run_sinusoids(*b, 1);
    ASSERT_TRUE(other->step().is_ok());
  }
  EXPECT_TRUE(same_bits(a->torso_position(), b->torso_position()));
  EXPECT_TRUE(same_bits(all_states(*a), all_states(*b)));
  // the gait went somewhere: the comparison is not of two robots standing still
  const Vec3 t = a->torso_position();
  EXPECT_GT(std::hypot(t.x, t.y), 0.1);
}

TEST_F(WorldTest, ConcurrentThreadsGiveBitIdenticalStates) {
  constexpr int kThreads = 4;
  for (const Stepper stepper : {Stepper::kWorldStep, Stepper::kQuickStep}) {
    SCOPED_TRACE(stepper == Stepper::kWorldStep ? "dWorldStep" : "dWorldQuickStep, 8 iterations");
    PhysicsParams p = physics_params({});
    p.stepper = stepper;
    // the reference, on this thread
    auto ref = RobotWorld::create(humanoid_, p);
    ASSERT_TRUE(ref);
    run_sinusoids(*ref, 2000);
    const std::vector<BodyState> expected = all_states(*ref);

    // four threads at once, each with its own ThreadPhysics and world
    std::vector<std::vector<BodyState>> got(kThreads);
    std::vector<std::string> errors(kThreads);
    std::vector<std::thread> threads;
    for (int t = 0; t < kThreads; ++t) {
      threads.emplace_back([&, t] {
        ThreadPhysics physics;
        if (!physics.status().is_ok()) {
          errors[t] = physics.status().message();
          return;
        }
        auto w = RobotWorld::create(humanoid_, p);
        if (!w) {
          errors[t] = w.status().message();
          return;
        }
        if (const Status s = step_sinusoids(*w, 2000); !s.is_ok()) {
          errors[t] = s.message();
          return;
        }
        if (w->ode_messages() != 0) errors[t] = "ODE messages: " + last_ode_message();
        got[t] = all_states(*w);
      });
    }
    for (std::thread& th : threads) th.join();
    for (int t = 0; t < kThreads; ++t) {
      EXPECT_EQ(errors[t], "") << "thread " << t;
      EXPECT_TRUE(same_bits(got[t], expected)) << "thread " << t;
    }

    // a world built here and stepped half here, half on another thread, is the same world
    auto moved = RobotWorld::create(humanoid_, p);
    ASSERT_TRUE(moved);
    run_sinusoids(*moved, 1000);
    std::string error;
    std::thread other([&] {
      ThreadPhysics physics;
      error = step_sinusoids(*moved, 1000).message();
    });
    other.join();
    EXPECT_EQ(error, "");
    EXPECT_TRUE(same_bits(all_states(*moved), expected));
  }
}

// 7. reset() leaves nothing behind: a reused world repeats a fresh world's episode bit for bit
TEST_F(WorldTest, ResetRepeatsAFreshWorldsEpisode) {
  for (const Stepper stepper : {Stepper::kWorldStep, Stepper::kQuickStep}) {
    SCOPED_TRACE(stepper == Stepper::kWorldStep ? "dWorldStep" : "dWorldQuickStep, 8 iterations");
    PhysicsParams p = physics_params({});
    p.stepper = stepper;
    auto used = RobotWorld::create(humanoid_, p);
    ASSERT_TRUE(used);
    // an unrelated first episode: flailing at full speed until it lies on the ground
    std::vector<float> a(humanoid_.actuator_count());
    for (int i = 0; i < 700; ++i) {
      for (std::size_t k = 0; k < a.size(); ++k) a[k] = ((i / 50 + static_cast<int>(k)) % 2) ? 1.0f : -1.0f;
      ASSERT_TRUE(used->apply_actions(a).is_ok());
      ASSERT_TRUE(used->step().is_ok());
    }
    ASSERT_LT(used->torso_position().z, 1.0) << "the first episode should end lying down";
    used->reset();
    EXPECT_EQ(used->step_count(), 0);

    auto fresh = RobotWorld::create(humanoid_, p);
    ASSERT_TRUE(fresh);
    EXPECT_TRUE(same_bits(all_states(*used), all_states(*fresh)));
    std::vector<float> su(humanoid_.sensor_count());
    std::vector<float> sf(humanoid_.sensor_count());
    for (int i = 0; i < 2000; ++i) {
      ASSERT_TRUE(used->read_sensors(su).is_ok());
      ASSERT_TRUE(fresh->read_sensors(sf).is_ok());
      ASSERT_EQ(std::memcmp(su.data(), sf.data(), su.size() * sizeof(float)), 0) << "sensors differ at step " << i;
      run_sinusoids(*used, 1);
      run_sinusoids(*fresh, 1);
    }
    EXPECT_TRUE(same_bits(all_states(*used), all_states(*fresh)));
  }
}

// 8. a blow-up is data: finite() turns false, nothing crashes, and reset() recovers the world
TEST_F(WorldTest, BlowUpIsDetectedWithoutCrashing) {
  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  std::vector<float> s(humanoid_.sensor_count());
  const std::vector<BodyState> initial = all_states(*w);
  const int shank = humanoid_.find_body("shank_l");
  // a NaN velocity, a velocity beyond the safe bound (at 1e200 ODE itself would abort), an infinite spin
  const std::vector<std::pair<Vec3, Vec3>> kicks = {
      {{kNan, 0.0, 0.0}, {}},
      {{1e200, 0.0, -1e200}, {}},
      {{}, {0.0, std::numeric_limits<double>::infinity(), 0.0}},
      {{2.0 * kMaxSafeSpeed, 0.0, 0.0}, {}},
  };
  for (const auto& [linear, angular] : kicks) {
    w->reset();
    ASSERT_TRUE(w->finite());
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(w->step().is_ok());
    w->set_body_velocity(shank, linear, angular);
    EXPECT_FALSE(w->finite());
    // stepping a blown-up world is a no-op, not a crash; its sensors can still be read
    for (int i = 0; i < 5; ++i) EXPECT_TRUE(w->step().is_ok());
    EXPECT_EQ(w->step_count(), 10);
    EXPECT_FALSE(w->finite());
    EXPECT_TRUE(w->read_sensors(s).is_ok());
  }
  // a kick within the safe bound (7 km/s) is stepped as physics: the joints share it out, ODE survives
  w->reset();
  const double e0 = w->total_energy();
  w->set_body_velocity(shank, {0.5 * kMaxSafeSpeed, 0.0, -0.5 * kMaxSafeSpeed}, {});
  EXPECT_TRUE(w->finite());
  EXPECT_GT(w->total_energy() - e0, 1e6);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(w->step().is_ok());
  EXPECT_EQ(w->step_count(), 100);
  EXPECT_TRUE(w->finite());
  EXPECT_GT(w->max_linear_speed(), 10.0);
  // reset() brings back the initial state bit for bit
  w->reset();
  EXPECT_TRUE(w->finite());
  EXPECT_TRUE(same_bits(all_states(*w), initial));
}

// 9b. absurd actions are clamped (NaN reads as 0, +-inf as +-1), even on the strongest, fastest motors
TEST_F(WorldTest, AbsurdActionsAreClampedAndCannotBreakTheWorld) {
  RobotModel strong = humanoid_;
  for (Joint& j : strong.joints) {
    for (JointDof& d : j.dofs) {
      d.max_torque = kMaxMotorTorque;
      d.max_speed = kMaxMotorSpeed;
    }
  }
  const int n = strong.dof();
  const float inf = std::numeric_limits<float>::infinity();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  auto odd = RobotWorld::create(strong, physics_params({}));
  auto sane = RobotWorld::create(strong, physics_params({}));
  ASSERT_TRUE(odd && sane);
  std::vector<float> a(n);
  std::vector<float> b(n);
  for (int i = 0; i < 1000; ++i) {
    for (int k = 0; k < n; ++k) {
      const int pick = (i / 20 + k) % 4;
      a[k] = pick == 0 ? inf : pick == 1 ? -1e30f : pick == 2 ? nan : 0.25f;
      b[k] = pick == 0 ? 1.0f : pick == 1 ? -1.0f : pick == 2 ? 0.0f : 0.25f;
    }
    ASSERT_TRUE(odd->apply_actions(a).is_ok());
    ASSERT_TRUE(sane->apply_actions(b).is_ok());
    ASSERT_TRUE(odd->step().is_ok());
    ASSERT_TRUE(sane->step().is_ok());
  }
  EXPECT_TRUE(same_bits(all_states(*odd), all_states(*sane)));
  EXPECT_TRUE(odd->finite());
}

// a robot at the corners of the limits (the smallest, lightest bodies on the heaviest, largest one,
// driven by the strongest, fastest motors) passes ODE's mass checks and steps without ODE aborting
// the process; its world may still blow up, which step() reports as data (BlowUpIsDetectedWithoutCrashing)
TEST_F(WorldTest, BodiesAtTheLimitsStepWithoutOdeAssertions) {
  auto corners = parse_robot(
      fmt::format("robot corners\n"
                  "body big box {0} {0} 1 mass {1} at 0 0 5\n"
                  "body dot sphere {2} mass {3} at 0 0 10\n"
                  "body chip box {2} {2} {2} mass {3} at 0 4 10\n"
                  "body pin capsule radius {2} length {2} axis x mass {3} at 0 -4 10\n"
                  "body rod box {0} {2} {2} mass {3} at 0 0 12\n"
                  "joint a hinge big dot anchor 0 0 9.9 axis 0 1 0 limits -3 3 torque {4} speed {5}\n"
                  "joint b universal big chip anchor 0 4 9.9 axes 1 0 0 0 0 1 limits -3 3 -3 3 "
                  "torque {4} {4} speed {5} {5}\n"
                  "joint c hinge big pin anchor 0 -4 9.9 axis 1 0 0 limits -3 3 torque {4} speed {5}\n"
                  "joint d hinge big rod anchor 0 0 11.9 axis 0 0 1 limits -3 3 torque {4} speed {5}\n",
                  kMaxShapeSize, kMaxBodyMass, kMinShapeSize, kMinBodyMass, kMaxMotorTorque, kMaxMotorSpeed),
      "corners.robot");
  ASSERT_TRUE(corners) << corners.status().message();
  auto w = RobotWorld::create(*corners, physics_params({}));
  ASSERT_TRUE(w) << w.status().message();
  std::vector<float> a(static_cast<std::size_t>(w->dof()));
  for (int i = 0; i < 2000; ++i) {
    // full speed one way, then the other, every 0.25 s
    std::fill(a.begin(), a.end(), (i / 50) % 2 == 0 ? 1.0f : -1.0f);
    ASSERT_TRUE(w->apply_actions(a).is_ok());
    ASSERT_TRUE(w->step().is_ok());
  }
}

// the threading guard is required and single per thread
TEST_F(WorldTest, ThreadPhysicsIsRequiredAndSinglePerThread) {
  ThreadPhysics second;
  EXPECT_EQ(second.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(ThreadPhysics::current(), &*physics_);

  auto w = RobotWorld::create(humanoid_, physics_params({}));
  ASSERT_TRUE(w);
  Status step_status;
  Status create_status;
  std::thread bare([&] {
    step_status = w->step();
    auto made = RobotWorld::create(humanoid_, physics_params({}));
    create_status = made ? Status::ok() : made.status();
  });
  bare.join();
  EXPECT_EQ(step_status.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(step_status.message().find("ThreadPhysics"), std::string::npos) << step_status.message();
  EXPECT_EQ(create_status.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(w->step_count(), 0);
}

}  // namespace
}  // namespace evo::sim
