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

Status check_controller(const RobotModel& model, const ElmanShape& net) {
  if (net.inputs != model.sensor_count()) {
    return invalid_argument("elman inputs = " + std::to_string(net.inputs) + " does not match robot " + model.name +
                            ": it has " + std::to_string(model.sensor_count()) + " sensors");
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
  return run_walk_episode(world, net, genome, p, scratch, nullptr);
}

Expected<EpisodeResult> run_walk_episode(RobotWorld& world, const ElmanShape& net, const float* genome,
                                         const WalkParams& p, EpisodeScratch& scratch, const Perturbation* kick,
                                         const StepObserver& observe) {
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
  scratch.resize(net);

  // initial pose at rest, empty context; the first reading checks that the inputs fit the sensors
  world.reset();
  std::fill(scratch.context.begin(), scratch.context.end(), 0.0f);
  if (Status s = world.read_sensors(scratch.sensors); !s.is_ok()) {
    return invalid_argument("elman inputs = " + std::to_string(net.inputs) +
                            " does not match the robot: " + s.message());
  }
  if (observe) observe(world);
  const Vec3 start = world.torso_position();
  const double fall_height = p.fall_height_fraction * start.z;
  const std::int64_t total = std::llround(p.seconds / world.params().dt);

  EpisodeResult r;
  for (std::int64_t i = 0; i < total; ++i) {
    // a control step: sensors -> one Elman step -> actions, held for control_every physics steps
    if (i % p.control_every == 0) {
      EVO_RETURN_IF_ERROR(world.read_sensors(scratch.sensors));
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
    r.distance = world.torso_position().x - start.x;
    r.fitness = static_cast<float>(r.distance);
  }
  return r;
}

}  // namespace evo::sim
