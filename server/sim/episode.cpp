// One walking episode: the control loop around RobotWorld (docs/PHYSICS.md, "Episodes and the worker pool").
#include "sim/episode.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <string>

#include "control/elman.hpp"
#include "evo/hd_math.hpp"
#include "evo/rng.hpp"

namespace evo::sim {
namespace {

// A uniform double in [-1, 1) from one word.
double signed_unit(std::uint32_t w) { return 2.0 * static_cast<double>(unit_float(w)) - 1.0; }

}  // namespace

EpisodeStart draw_start(const StartNoise& noise, int dofs, double dt, std::uint64_t seed, std::int64_t generation,
                        int start) {
  EpisodeStart s;
  const auto g = static_cast<std::uint32_t>(generation);
  const auto who = static_cast<std::uint32_t>(start);
  if (noise.joint_angle > 0.0 || noise.joint_speed > 0.0) {
    s.angle.resize(static_cast<std::size_t>(dofs));
    s.speed.resize(static_cast<std::size_t>(dofs));
    for (int d = 0; d < dofs; ++d) {
      const Draw draw = philox_draw(seed, g, who, static_cast<std::uint32_t>(d), Purpose::kStart);
      s.angle[static_cast<std::size_t>(d)] = noise.joint_angle * signed_unit(draw.w[0]);
      s.speed[static_cast<std::size_t>(d)] = noise.joint_speed * signed_unit(draw.w[1]);
    }
  }
  if (noise.push_speed > 0.0) {
    const Draw draw = philox_draw(seed, g, who, static_cast<std::uint32_t>(dofs), Purpose::kStart);
    const double turn = static_cast<double>(unit_float(draw.w[0]));
    s.push = {noise.push_speed * hd_cos_2pi(turn), noise.push_speed * hd_cos_2pi(turn - 0.25), 0.0};
    s.push_step = std::llround(noise.push_at / dt);
  }
  return s;
}

ObservationStats::ObservationStats(int inputs)
    : sum_(static_cast<std::size_t>(inputs), 0.0), sum_sq_(static_cast<std::size_t>(inputs), 0.0) {}

void ObservationStats::add(std::span<const float> inputs) {
  for (std::size_t i = 0; i < sum_.size(); ++i) {
    const double x = inputs[i];
    sum_[i] += x;
    sum_sq_[i] += x * x;
  }
  count_ += 1.0;
}

void ObservationStats::merge(const ObservationStats& other) {
  for (std::size_t i = 0; i < sum_.size(); ++i) {
    sum_[i] += other.sum_[i];
    sum_sq_[i] += other.sum_sq_[i];
  }
  count_ += other.count_;
}

void ObservationStats::clear() {
  std::fill(sum_.begin(), sum_.end(), 0.0);
  std::fill(sum_sq_.begin(), sum_sq_.end(), 0.0);
  count_ = 0.0;
}

void ObservationStats::assign(double count, std::vector<double> sum, std::vector<double> sum_of_squares) {
  count_ = count;
  sum_ = std::move(sum);
  sum_sq_ = std::move(sum_of_squares);
}

ObservationNorm ObservationStats::norm() const {
  ObservationNorm n;
  n.mean.resize(sum_.size());
  n.scale.resize(sum_.size());
  const double count = count_ + kPrior;
  for (std::size_t i = 0; i < sum_.size(); ++i) {
    const double mean = sum_[i] / count;
    const double variance = std::max((sum_sq_[i] + kPrior) / count - mean * mean, kPrior);
    n.mean[i] = static_cast<float>(mean);
    n.scale[i] = static_cast<float>(1.0 / std::sqrt(variance));
  }
  return n;
}

void EpisodeScratch::resize(const ElmanShape& net) {
  sensors.resize(static_cast<std::size_t>(net.inputs));
  actions.resize(static_cast<std::size_t>(net.outputs));
  context.resize(static_cast<std::size_t>(net.hidden));
  hidden.resize(static_cast<std::size_t>(net.hidden));
}

int controller_inputs(const RobotModel& model, bool goal, bool clock) {
  return model.sensor_count() + (goal ? kGoalSensors : 0) + (clock ? kClockInputs : 0);
}

Status check_controller(const RobotModel& model, const ElmanShape& net, bool goal, bool clock) {
  if (net.inputs != controller_inputs(model, goal, clock)) {
    return invalid_argument("elman inputs = " + std::to_string(net.inputs) + " does not match robot " + model.name +
                            ": it has " + std::to_string(model.sensor_count()) + " sensors" +
                            (goal ? ", the goal task adds " + std::to_string(kGoalSensors) : std::string()) +
                            (clock ? ", the clock adds " + std::to_string(kClockInputs) : std::string()));
  }
  if (net.outputs != model.actuator_count()) {
    return invalid_argument("elman outputs = " + std::to_string(net.outputs) + " does not match robot " + model.name +
                            ": it has " + std::to_string(model.actuator_count()) + " actuators");
  }
  if (net.hidden < 0) return invalid_argument("elman hidden = " + std::to_string(net.hidden) + " must be >= 0");
  return Status::ok();
}

float aggregate_fitness(const float* episode_fitness, int episodes, Aggregate aggregate) {
  if (aggregate == Aggregate::kMean) {
    double sum = 0.0;
    for (int e = 0; e < episodes; ++e) sum += episode_fitness[e];
    return static_cast<float>(sum / episodes);
  }
  float worst = episode_fitness[0];
  for (int e = 0; e < episodes; ++e) {
    if (std::isnan(episode_fitness[e])) return episode_fitness[e];
    worst = std::min(worst, episode_fitness[e]);
  }
  return worst;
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

Vec3 Episode::feet_centre(const RobotWorld& world) const {
  Vec3 c;
  const int feet = world.foot_count();
  for (int f = 0; f < feet; ++f) {
    const Vec3 p = world.foot_position(f);
    c = {c.x + p.x, c.y + p.y, c.z + p.z};
  }
  return feet > 0 ? Vec3{c.x / feet, c.y / feet, c.z / feet} : c;
}

Status Episode::read_inputs(const RobotWorld& world, std::span<float> inputs) {
  const bool goal = setup_.destination != nullptr;
  const bool clock = setup_.walk->clock_hz > 0.0;
  const std::size_t clock_inputs = clock ? kClockInputs : 0;
  const std::size_t read = inputs.size() - clock_inputs;  // the robot's sensors and the goal's
  const std::size_t robot = read - (goal ? kGoalSensors : 0);
  EVO_RETURN_IF_ERROR(world.read_sensors(inputs.first(robot)));
  if (goal) goal_sensors(world, goal_x_, goal_y_, inputs.data() + robot);
  if (setup_.stats != nullptr) setup_.stats->add(inputs.first(read));
  if (setup_.norm != nullptr) {
    for (std::size_t i = 0; i < read; ++i) {
      const float z = (inputs[i] - setup_.norm->mean[i]) * setup_.norm->scale[i];
      inputs[i] = std::clamp(z, -kObservationClip, kObservationClip);
    }
  }
  if (clock) {
    // the clock's phase in turns; sin and cos without libm, so that every machine reads the same bits
    const double turns = setup_.walk->clock_hz * world.time();
    inputs[read] = static_cast<float>(hd_cos_2pi(turns - 0.25));
    inputs[read + 1] = static_cast<float>(hd_cos_2pi(turns));
  }
  return Status::ok();
}

Status Episode::begin(RobotWorld& world, const EpisodeSetup& setup, std::span<float> inputs,
                      const StepObserver& observe) {
  if (setup.walk == nullptr) return invalid_argument("Episode::begin: setup.walk is null");
  setup_ = setup;
  const WalkParams& p = *setup.walk;
  running_ = fell_ = blew_up_ = false;
  upright_ = true;
  const bool goal = setup.destination != nullptr;
  const std::size_t extra = (goal ? kGoalSensors : 0) + (p.clock_hz > 0.0 ? kClockInputs : 0);
  if (inputs.size() < extra) {
    return invalid_argument("elman inputs = " + std::to_string(inputs.size()) + " leaves no room for the " +
                            std::to_string(extra) + " goal and clock inputs");
  }
  // the initial pose at rest, perturbed as the start says; its reading is the first control step's inputs
  world.reset();
  if (setup.start != nullptr && !setup.start->angle.empty()) {
    EVO_RETURN_IF_ERROR(world.perturb_start(setup.start->angle, setup.start->speed));
  }
  start_ = world.torso_position();
  feet_start_ = feet_centre(world);
  start_height_ = start_.z;
  const Destination d = goal ? *setup.destination : Destination{};
  goal_x_ = start_.x + d.x;
  goal_y_ = start_.y + d.y;
  const int feet = world.foot_count();
  gait_ = GaitMetrics{};
  gait_.footfalls.assign(static_cast<std::size_t>(feet), 0);
  foot_last_.resize(static_cast<std::size_t>(feet));
  touching_.resize(static_cast<std::size_t>(feet));
  air_steps_.assign(static_cast<std::size_t>(feet), 0);
  for (int f = 0; f < feet; ++f) {
    foot_last_[static_cast<std::size_t>(f)] = world.foot_position(f);
    touching_[static_cast<std::size_t>(f)] = world.foot_contact(f) ? 1 : 0;
  }
  last_footfall_ = -1;
  actions_.assign(static_cast<std::size_t>(world.dof()), 0.0f);
  if (Status s = read_inputs(world, inputs); !s.is_ok()) {
    return invalid_argument("elman inputs = " + std::to_string(inputs.size()) + " does not match the robot" +
                            (goal ? " and the goal sensors: " : ": ") + s.message());
  }
  if (observe) observe(world);
  total_ = std::llround(p.seconds / world.params().dt);
  running_ = total_ > 0;
  return Status::ok();
}

bool Episode::measure(const RobotWorld& world) {
  const WalkParams& p = *setup_.walk;
  const double dt = world.params().dt;
  const Vec3 torso = world.torso_position();
  const double height = torso.z / start_height_;
  const double up = world.torso_uprightness();
  gait_.min_height_fraction = std::min(gait_.min_height_fraction, height);
  gait_.min_uprightness = std::min(gait_.min_uprightness, up);
  gait_.lateral_drift = std::max(gait_.lateral_drift, std::fabs(torso.y - start_.y));
  gait_.energy += world.motor_power() * dt;
  if (world.non_foot_contact()) gait_.non_foot_seconds += dt;
  for (int f = 0; f < world.foot_count(); ++f) {
    const std::size_t k = static_cast<std::size_t>(f);
    const Vec3 at = world.foot_position(f);
    const bool touching = world.foot_contact(f);
    if (touching && touching_[k]) {
      gait_.slip += std::sqrt((at.x - foot_last_[k].x) * (at.x - foot_last_[k].x) +
                              (at.y - foot_last_[k].y) * (at.y - foot_last_[k].y));
    }
    if (touching && !touching_[k] && static_cast<double>(air_steps_[k]) * dt >= kFootfallAirSeconds) {
      ++gait_.footfalls[k];
      if (last_footfall_ >= 0 && last_footfall_ != f) ++gait_.alternations;
      last_footfall_ = f;
    }
    air_steps_[k] = touching ? 0 : air_steps_[k] + 1;
    touching_[k] = touching ? 1 : 0;
    foot_last_[k] = at;
  }
  const bool upright = height >= p.upright.min_height_fraction && up >= p.upright.min_uprightness;
  if (upright && upright_) gait_.upright_seconds = world.time();
  upright_ = upright_ && upright;
  return upright;
}

Status Episode::advance(RobotWorld& world, std::span<const float> outputs, std::span<float> inputs,
                        const StepObserver& observe) {
  if (!running_) return internal_error("Episode::advance: the episode is over");
  const WalkParams& p = *setup_.walk;
  std::span<const float> actions = outputs;
  if (p.action_smoothing < 1.0) {
    // a first-order low-pass from the last actions toward the outputs (as apply_actions reads them)
    const float alpha = static_cast<float>(p.action_smoothing);
    for (std::size_t i = 0; i < actions_.size(); ++i) {
      const float y = std::isnan(outputs[i]) ? 0.0f : std::clamp(outputs[i], -1.0f, 1.0f);
      actions_[i] += alpha * (y - actions_[i]);
    }
    actions = actions_;
  }
  EVO_RETURN_IF_ERROR(p.actuation == Actuation::kPosition ? world.apply_position_targets(actions, p.position_gain)
                                                           : world.apply_actions(actions));
  const EpisodeStart* start = setup_.start;
  const double fall_height = p.fall_height_fraction * start_height_;
  for (int k = 0; k < p.control_every && world.step_count() < total_; ++k) {
    EVO_RETURN_IF_ERROR(world.step());
    if (start != nullptr && world.step_count() == start->push_step) world.push(start->push);
    if (observe) observe(world);
    // a blow-up is data: worst fitness, and the pool counts it
    if (!world.finite()) {
      blew_up_ = true;
      break;
    }
    const bool upright = measure(world);
    if (p.fitness == WalkFitness::kWalking ? !upright : world.torso_position().z < fall_height) {
      fell_ = true;
      break;
    }
  }
  running_ = !blew_up_ && !fell_ && world.step_count() < total_;
  return running_ ? read_inputs(world, inputs) : Status::ok();
}

EpisodeResult Episode::result(const RobotWorld& world) const {
  EpisodeResult r;
  r.fell = fell_;
  r.blew_up = blew_up_;
  r.steps = world.step_count();
  r.seconds = world.time();
  r.gait = gait_;
  if (blew_up_) {
    r.distance = std::numeric_limits<double>::quiet_NaN();
    r.fitness = std::numeric_limits<float>::quiet_NaN();
    return r;
  }
  const Vec3 end = world.torso_position();
  const Vec3 feet = feet_centre(world);
  r.distance = end.x - start_.x;
  r.gait.torso_distance = r.distance;
  r.gait.feet_distance = feet.x - feet_start_.x;
  const WalkParams& p = *setup_.walk;
  const bool goal = setup_.destination != nullptr;
  // forward progress only: walking sideways or backwards earns nothing; for the goal task, progress
  // toward the destination
  double progress = r.distance;
  double feet_progress = r.gait.feet_distance;
  if (goal) {
    const Destination& d = *setup_.destination;
    const double d0 = std::sqrt(d.x * d.x + d.y * d.y);
    r.goal_distance = std::sqrt((goal_x_ - end.x) * (goal_x_ - end.x) + (goal_y_ - end.y) * (goal_y_ - end.y));
    const double feet_left =
        std::sqrt((goal_x_ - feet.x) * (goal_x_ - feet.x) + (goal_y_ - feet.y) * (goal_y_ - feet.y));
    const double feet_d0 = std::sqrt((goal_x_ - feet_start_.x) * (goal_x_ - feet_start_.x) +
                                     (goal_y_ - feet_start_.y) * (goal_y_ - feet_start_.y));
    progress = d0 - r.goal_distance;
    feet_progress = feet_d0 - feet_left;
    if (p.fitness == WalkFitness::kDistance) {
      r.fitness = static_cast<float>(progress / d0);
      return r;
    }
  }
  if (p.fitness == WalkFitness::kDistance) {
    r.fitness = static_cast<float>(r.distance);
    return r;
  }
  const FitnessTerms& t = p.terms;
  const double counted = std::min(progress, feet_progress + t.feet_lead);
  r.fitness = static_cast<float>(t.distance * counted + t.survival * gait_.upright_seconds - t.energy * gait_.energy -
                                 (fell_ ? t.fall_penalty : 0.0));
  return r;
}

Expected<EpisodeResult> run_walk_episode(RobotWorld& world, const ElmanShape& net, const float* genome,
                                         const EpisodeSetup& setup, EpisodeScratch& scratch,
                                         const StepObserver& observe) {
  if (net.hidden < 0 || net.inputs < 0) {
    return invalid_argument("elman shape inputs = " + std::to_string(net.inputs) +
                            ", hidden = " + std::to_string(net.hidden) + " must be >= 0");
  }
  if (net.outputs != world.dof()) {
    return invalid_argument("elman outputs = " + std::to_string(net.outputs) + " does not match the robot: it has " +
                            std::to_string(world.dof()) + " actuators");
  }
  if (genome == nullptr) return invalid_argument("run_walk_episode: genome is null");
  const EpisodeStart* start = setup.start;
  if (start != nullptr && !start->angle.empty() &&
      (start->angle.size() != static_cast<std::size_t>(world.dof()) || start->speed.size() != start->angle.size())) {
    return invalid_argument("episode start: " + std::to_string(start->angle.size()) + " angles for a robot of " +
                            std::to_string(world.dof()) + " DOFs");
  }
  scratch.resize(net);
  // an empty context, then per control step: inputs -> one Elman step -> outputs
  std::fill(scratch.context.begin(), scratch.context.end(), 0.0f);
  Episode episode;
  EVO_RETURN_IF_ERROR(episode.begin(world, setup, scratch.sensors, observe));
  while (episode.running()) {
    control::elman_step_robot(net, genome, scratch.sensors.data(), scratch.context.data(), scratch.hidden.data(),
                              scratch.actions.data());
    EVO_RETURN_IF_ERROR(episode.advance(world, scratch.actions, scratch.sensors, observe));
  }
  return episode.result(world);
}

}  // namespace evo::sim
