// The physics of one robot episode: an ODE world built from a RobotModel (docs/PHYSICS.md).
//
// One RobotWorld per robot; a worker thread owns a ThreadPhysics and steps any number of worlds,
// one at a time. Each control step reads the sensors into a float span, applies the controller's
// actions from a float span, and steps the physics:
//
//   init_ode_process();                       // once, main thread
//   ThreadPhysics physics;                    // once per thread that calls ODE, main thread too
//   auto world = RobotWorld::create(model, physics_params({}));   // or a compiled job's physics
//   world->reset();
//   while (...) {
//     world->read_sensors(sensors);           // model.sensor_count() floats, SensorLayout order
//     world->apply_actions(actions);          // model.actuator_count() floats in [-1, 1]
//     world->step();
//     if (!world->finite()) break;            // a blow-up is data: worst fitness, counted warning
//   }
//
// The same model, params and action sequence give bit-identical states on every run and on
// every thread (dWorldStep, a fixed collision order, no hidden state that reset() leaves behind).
// No exception leaves this API; errors are Status / Expected. ODE's warnings are counted; its
// errors and assertions still end the process (docs/PHYSICS.md says which and why they stay away).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>

#include "evo/robot.hpp"
#include "evo/robot_task.hpp"
#include "evo/status.hpp"

namespace evo::sim {

// Initialises ODE for this process (dInitODE2) and installs evo's ODE message handlers; call it
// from the main thread before any other thread uses ODE; later calls return the first result.
Status init_ode_process();

// The number of ODE messages (warnings such as "LCP internal error") raised on this thread so far.
std::int64_t ode_message_count();

// The text of the last ODE message raised on this thread, or "" when there was none.
std::string last_ode_message();

namespace detail {
struct StepThreading;  // an ODE self-threaded threading implementation, shared by reference count
}  // namespace detail

// Makes the calling thread fit to call ODE: ODE's thread data plus this thread's threading
// implementation, which every world stepped on the thread uses (docs/PLATFORM.md: worlds stepped in parallel
// must not share ODE's default one). Construct one at the start of each thread that creates, steps
// or destroys worlds, the main thread included, after init_ode_process(); not copyable or movable.
class ThreadPhysics {
 public:
  // Allocates ODE's data for this thread and a self-threaded implementation; see status().
  ThreadPhysics();
  // Detaches from the thread; worlds still bound to the implementation keep it alive.
  ~ThreadPhysics();
  ThreadPhysics(const ThreadPhysics&) = delete;
  ThreadPhysics& operator=(const ThreadPhysics&) = delete;

  // Ok, or why this thread cannot use ODE (no init_ode_process(), allocation failed, a second guard).
  const Status& status() const { return status_; }

  // The calling thread's working guard, or nullptr when it has none.
  static ThreadPhysics* current();

  // The threading implementation that worlds stepped on this thread attach to.
  const std::shared_ptr<detail::StepThreading>& threading() const { return threading_; }

 private:
  Status status_;
  std::shared_ptr<detail::StepThreading> threading_;
  bool registered_ = false;
};

// Makes sure the calling thread may use ODE for a while: the process set up (init_ode_process) and, where the
// thread has no guard yet, one made in `guard`, which the caller keeps for as long as it uses ODE.
Status use_ode_on_this_thread(std::optional<ThreadPhysics>& guard);

// Bounds of a sane body state: beyond them a world counts as blown up and is no longer stepped,
// because ODE aborts the process on some huge states (a body at 1e150 rad/s fails an internal
// assertion while normalising its quaternion); ODE was measured to step 1e6 m/s without harm.
inline constexpr double kMaxSafePosition = 1e6;      // m from the origin
inline constexpr double kMaxSafeSpeed = 1e4;         // m/s
inline constexpr double kMaxSafeAngularSpeed = 1e4;  // rad/s

// The state of one rigid body, world frame.
struct BodyState {
  Vec3 position;          // centre of the body's shape, m
  Quat orientation;       // body frame to world frame
  Vec3 linear_velocity;   // m/s
  Vec3 angular_velocity;  // rad/s, world frame
};

// One robot in its own ODE world on a ground plane z = 0; used by one thread at a time.
class RobotWorld {
 public:
  // Builds the world for `model` (already valid by parse_robot) in its initial pose; the calling
  // thread needs a ThreadPhysics; the model is copied where needed and need not outlive the world.
  static Expected<RobotWorld> create(const RobotModel& model, const PhysicsParams& params);

  // Moves the world; a moved-from world may only be destroyed or assigned to.
  RobotWorld(RobotWorld&&) noexcept;
  RobotWorld& operator=(RobotWorld&&) noexcept;
  // Destroys the ODE objects; any thread with a ThreadPhysics may do it.
  ~RobotWorld();

  // Puts the robot back in its initial pose at rest with zero actions and step count 0, bit for bit
  // the state of a fresh world; allocates nothing.
  void reset();

  // Writes the sensors in RobotModel::sensor_layout() order (joint angles and rates; gravity's unit
  // direction and the angular velocity, both in the torso frame; torso z; foot contacts 0/1 from
  // the latest contact test); out must hold exactly sensor_count() floats.
  Status read_sensors(std::span<float> out) const;

  // Sets each motor's target velocity to action * max_speed (actions clamped to [-1, 1], NaN read as
  // 0), with at most the motor's torque; actions must hold exactly actuator_count() floats.
  Status apply_actions(std::span<const float> actions);
  // Position actuation: action a asks for the angle a * hi (a >= 0) or -a * lo (a < 0) of its joint's limits
  // [lo, hi], and the motor's target velocity is position_gain * (that angle - the joint's), within
  // +-max_speed and with at most the motor's torque; clamping and NaN as apply_actions.
  Status apply_position_targets(std::span<const float> actions, double position_gain);

  // Advances one dt: contacts found at the current state, one ODE step, contacts found again for the
  // sensors; a non-finite world is left as it is; fails without a ThreadPhysics or when ODE runs out of memory.
  Status step();

  // The number of steps since the last reset().
  std::int64_t step_count() const { return steps_; }

  // Simulated seconds since the last reset().
  double time() const { return static_cast<double>(steps_) * params_.dt; }

  // The torso's position (its shape's centre), m.
  Vec3 torso_position() const;
  // A world-frame vector in the torso's frame.
  Vec3 torso_frame(const Vec3& world) const;

  // True while every body's position, orientation and velocities are finite and within the kMaxSafe*
  // bounds; false is a blow-up: the episode is over (worst fitness) and step() leaves the world alone.
  bool finite() const;

  // The speed of the fastest body, m/s (an explosion shows here before it turns into NaN).
  double max_linear_speed() const;

  // Kinetic plus gravitational potential energy (zero at z = 0) of all bodies, J.
  double total_energy() const;

  // One body's state, in model body order.
  BodyState body_state(int body) const;

  // Sets one body's velocities (world frame); for tests and perturbations, e.g. a NaN to check finite().
  void set_body_velocity(int body, const Vec3& linear, const Vec3& angular);

  // From the initial pose (just after reset()): turns every motorised DOF d by angle[d], rad, and sets its
  // speed to speed[d], rad/s, turning its joint's side away from the torso as a rigid body, then moves the
  // robot vertically so that its lowest point is where the initial pose has it. Both spans hold dof() values.
  Status perturb_start(std::span<const double> angle, std::span<const double> speed);

  // Adds `velocity` (world frame, m/s) to every body's linear velocity: a push of the whole robot.
  void push(const Vec3& velocity);

  // Whether foot `foot` (index into RobotModel::feet) touched the ground at the last contact test.
  bool foot_contact(int foot) const;

  // The number of feet, and foot `foot`'s body centre, m.
  int foot_count() const;
  Vec3 foot_position(int foot) const;

  // Whether a body other than a foot touched the ground at the last contact test (a knee, a hand, the torso).
  bool non_foot_contact() const;

  // The cosine of the torso's tilt: of the angle between the world's up and the torso axis that pointed up
  // at the initial pose (1: as upright as it started).
  double torso_uprightness() const;

  // The motors' mechanical power in the last step, W: the sum over DOFs of |torque x joint speed|, the torque
  // being what the joint applied about its axis (ODE's joint feedback; 0 before the first step).
  double motor_power() const;

  // ODE messages (numerical warnings) raised while building this world and stepping it.
  std::int64_t ode_messages() const { return ode_messages_; }

  // The number of rigid bodies in the world.
  int body_count() const;

  // The number of joints in the world, contact joints not counted.
  int joint_count() const;

  // The number of motorised degrees of freedom (= actuators).
  int dof() const;

  // The sum of the ODE bodies' masses, kg.
  double total_mass() const;

  // The settings the world was built with.
  const PhysicsParams& params() const { return params_; }

 private:
  struct State;
  RobotWorld(std::unique_ptr<State> state, const PhysicsParams& params);
  Status wrong_action_count(std::size_t given) const;

  std::unique_ptr<State> s_;
  PhysicsParams params_;
  std::int64_t steps_ = 0;
  std::int64_t ode_messages_ = 0;
};

}  // namespace evo::sim
