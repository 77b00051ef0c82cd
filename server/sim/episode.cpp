// One walking episode: the control loop around RobotWorld (docs/PHYSICS.md, "Episodes and the worker pool").
#include "sim/episode.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <span>
#include <string>

#include "control/elman.hpp"

namespace evo::sim {
namespace {

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

Status validate(const WalkParams& p) {
  // the negated comparisons also refuse NaN
  if (!(p.seconds > 0.0 && p.seconds <= kMaxEpisodeSeconds)) {
    return invalid_argument("walk seconds = " + number(p.seconds) + " is out of range: must be in (0, " +
                            number(kMaxEpisodeSeconds) + "] s");
  }
  if (p.control_every < 1 || p.control_every > kMaxControlEvery) {
    return invalid_argument("walk control_every = " + std::to_string(p.control_every) +
                            " is out of range: must be in [1, " + std::to_string(kMaxControlEvery) + "] steps");
  }
  if (!(p.fall_height_fraction >= 0.0 && p.fall_height_fraction < 1.0)) {
    return invalid_argument("walk fall_height_fraction = " + number(p.fall_height_fraction) +
                            " is out of range: must be in [0, 1)");
  }
  return Status::ok();
}

void EpisodeScratch::resize(const ElmanShape& net) {
  sensors.resize(static_cast<std::size_t>(net.inputs));
  actions.resize(static_cast<std::size_t>(net.outputs));
  context.resize(static_cast<std::size_t>(net.hidden));
  hidden.resize(static_cast<std::size_t>(net.hidden));
}

Status check_controller(const RobotModel& model, const ElmanShape& net, bool goal) {
  if (net.inputs != model.sensor_count() + (goal ? kGoalSensors : 0)) {
    return invalid_argument("elman inputs = " + std::to_string(net.inputs) + " does not match robot " + model.name +
                            ": it has " + std::to_string(model.sensor_count()) + " sensors" +
                            (goal ? " and the goal task adds " + std::to_string(kGoalSensors) : std::string()));
  }
  if (net.outputs != model.actuator_count()) {
    return invalid_argument("elman outputs = " + std::to_string(net.outputs) + " does not match robot " + model.name +
                            ": it has " + std::to_string(model.actuator_count()) + " actuators");
  }
  if (net.hidden < 0) return invalid_argument("elman hidden = " + std::to_string(net.hidden) + " must be >= 0");
  return Status::ok();
}

Expected<EpisodeResult> run_walk_episode(RobotWorld& world, const ElmanShape& net, const float* genome,
                                         const WalkParams& p) {
  EpisodeScratch scratch;
  return run_walk_episode(world, net, genome, p, scratch);
}

float mean_over_trials(const float* trial_fitness, int trials) {
  double sum = 0.0;
  for (int t = 0; t < trials; ++t) sum += trial_fitness[t];
  return static_cast<float>(sum / trials);
}

void goal_sensors(const RobotWorld& world, double x, double y, float* out) {
  const Vec3 torso = world.torso_position();
  const double dx = x - torso.x;
  const double dy = y - torso.y;
  const Vec3 local = world.torso_frame({dx, dy, 0.0});
  const double planar = std::sqrt(local.x * local.x + local.y * local.y);
  out[0] = planar > 0.0 ? static_cast<float>(local.x / planar) : 0.0f;
  out[1] = planar > 0.0 ? static_cast<float>(local.y / planar) : 0.0f;
  out[2] = static_cast<float>(std::sqrt(dx * dx + dy * dy));
}

Expected<EpisodeResult> run_walk_episode(RobotWorld& world, const ElmanShape& net, const float* genome,
                                         const WalkParams& p, EpisodeScratch& scratch, const Destination* destination,
                                         const Perturbation* kick, const StepObserver& observe) {
  EVO_RETURN_IF_ERROR(validate(p));
  if (net.hidden < 0 || net.inputs < 0) {
    return invalid_argument("elman shape inputs = " + std::to_string(net.inputs) +
                            ", hidden = " + std::to_string(net.hidden) + " must be >= 0");
  }
  if (net.outputs != world.dof()) {
    return invalid_argument("elman outputs = " + std::to_string(net.outputs) + " does not match the robot: it has " +
                            std::to_string(world.dof()) + " actuators");
  }
  if (genome == nullptr) return invalid_argument("run_walk_episode: genome is null");
  if (kick != nullptr && (kick->body < 0 || kick->body >= world.body_count())) {
    return invalid_argument("perturbation body = " + std::to_string(kick->body) + " is out of range: the robot has " +
                            std::to_string(world.body_count()) + " bodies");
  }
  const int goal_inputs = destination != nullptr ? kGoalSensors : 0;
  if (net.inputs < goal_inputs) {
    return invalid_argument("elman inputs = " + std::to_string(net.inputs) + " leaves no room for the " +
                            std::to_string(kGoalSensors) + " goal sensors");
  }
  scratch.resize(net);
  const std::span<float> robot_sensors = std::span(scratch.sensors).first(scratch.sensors.size() - goal_inputs);

  // initial pose at rest, empty context; the first reading checks that the inputs fit the sensors
  world.reset();
  std::fill(scratch.context.begin(), scratch.context.end(), 0.0f);
  if (Status s = world.read_sensors(robot_sensors); !s.is_ok()) {
    return invalid_argument("elman inputs = " + std::to_string(net.inputs) + " does not match the robot" +
                            (goal_inputs ? " and the goal sensors: " : ": ") + s.message());
  }
  if (observe) observe(world);
  const Vec3 start = world.torso_position();
  // the goal task's destination, absolute
  const double goal_x = destination ? start.x + destination->x : 0.0;
  const double goal_y = destination ? start.y + destination->y : 0.0;
  const double fall_height = p.fall_height_fraction * start.z;
  const std::int64_t total = std::llround(p.seconds / world.params().dt);

  EpisodeResult r;
  for (std::int64_t i = 0; i < total; ++i) {
    // a control step: sensors -> one Elman step -> actions, held for control_every physics steps
    if (i % p.control_every == 0) {
      EVO_RETURN_IF_ERROR(world.read_sensors(robot_sensors));
      if (destination) goal_sensors(world, goal_x, goal_y, scratch.sensors.data() + robot_sensors.size());
      control::elman_step_robot(net, genome, scratch.sensors.data(), scratch.context.data(), scratch.hidden.data(),
                                scratch.actions.data());
      EVO_RETURN_IF_ERROR(world.apply_actions(scratch.actions));
    }
    EVO_RETURN_IF_ERROR(world.step());
    if (kick != nullptr && world.step_count() == kick->after_step) {
      world.set_body_velocity(kick->body, kick->linear, kick->angular);
    }
    if (observe) observe(world);
    // a blow-up is data: worst fitness, and the pool counts it
    if (!world.finite()) {
      r.blew_up = true;
      break;
    }
    if (world.torso_position().z < fall_height) {
      r.fell = true;
      break;
    }
  }

  // forward progress only: walking sideways or backwards earns nothing
  r.steps = world.step_count();
  r.seconds = world.time();
  if (r.blew_up) {
    r.distance = std::numeric_limits<double>::quiet_NaN();
    r.fitness = std::numeric_limits<float>::quiet_NaN();
  } else {
    const Vec3 end = world.torso_position();
    r.distance = end.x - start.x;
    r.fitness = static_cast<float>(r.distance);
    if (destination) {
      const double d0 = std::sqrt(destination->x * destination->x + destination->y * destination->y);
      r.goal_distance = std::sqrt((goal_x - end.x) * (goal_x - end.x) + (goal_y - end.y) * (goal_y - end.y));
      r.fitness = static_cast<float>((d0 - r.goal_distance) / d0);
    }
  }
  return r;
}

}  // namespace evo::sim
