#include "evo/robot_task.hpp"

#include "evo/hd_math.hpp"
#include "evo/job_spec.hpp"
#include "evo/spec_rules.hpp"

namespace evo {

PhysicsParams physics_params(const v1::PhysicsSpec& physics) {
  v1::JobSpec spec;
  *spec.mutable_physics() = physics;
  fill_spec_defaults(spec);
  const v1::PhysicsSpec& p = spec.physics();
  return {.dt = p.dt(),
          .stepper = from_name(p.stepper(), kStepperNames).value_or(Stepper::kWorldStep),
          .quick_step_iterations = p.quick_step_iterations(),
          .gravity = p.gravity(),
          .world_erp = p.world_erp(),
          .world_cfm = p.world_cfm(),
          .stop_erp = p.stop_erp(),
          .stop_cfm = p.stop_cfm(),
          .contact_soft_erp = p.contact_soft_erp(),
          .contact_soft_cfm = p.contact_soft_cfm(),
          .friction = p.friction(),
          .contact_max_correcting_vel = p.contact_max_correcting_vel(),
          .contact_surface_layer = p.contact_surface_layer(),
          .max_contacts = p.max_contacts(),
          .torque_scale = p.torque_scale()};
}

namespace {

v1::WalkSpec with_defaults(const v1::WalkSpec& walk) {
  v1::JobSpec spec;
  *spec.mutable_walk() = walk;
  fill_spec_defaults(spec);
  return spec.walk();
}

StartNoise start_noise(double joint_angle, double joint_speed, double push_speed, double push_at) {
  return {.joint_angle = joint_angle, .joint_speed = joint_speed, .push_speed = push_speed, .push_at = push_at};
}

// the cosine of `degrees` without libm, so that every machine draws the same bound
Upright upright(const v1::WalkCheck& c) {
  return {.min_height_fraction = c.min_height_fraction(),
          .min_uprightness = hd_cos_2pi(static_cast<double>(c.max_tilt_degrees()) / 360.0)};
}

}  // namespace

WalkParams walk_params(const v1::WalkSpec& spec) {
  const v1::WalkSpec w = with_defaults(spec);
  const v1::FitnessTerms& t = w.terms();
  const v1::Perturbation& n = w.start_noise();
  return {.seconds = w.seconds(),
          .control_every = w.control_every(),
          .fall_height_fraction = w.fall_height_fraction(),
          .fitness = from_name(w.fitness(), kWalkFitnessNames).value_or(WalkFitness::kDistance),
          .terms = {.distance = t.distance(),
                    .survival = t.survival(),
                    .energy = t.energy(),
                    .fall_penalty = t.fall_penalty(),
                    .feet_lead = t.feet_lead()},
          .upright = upright(w.check()),
          .starts = w.starts(),
          .aggregate = from_name(w.aggregate(), kAggregateNames).value_or(Aggregate::kMean),
          .start_noise = start_noise(n.joint_angle(), n.joint_speed(), n.push_speed(), n.push_at()),
          .clock_hz = w.clock_hz(),
          .action_smoothing = w.action_smoothing(),
          .normalize_observations = w.normalize_observations(),
          .actuation = from_name(w.actuation(), kActuationNames).value_or(Actuation::kVelocity),
          .position_gain = w.position_gain()};
}

WalkCheck walk_check(const v1::WalkSpec& spec) {
  const v1::WalkCheck c = with_defaults(spec).check();
  return {.distance = c.distance(),
          .seconds = c.seconds(),
          .upright = upright(c),
          .max_foot_share = c.max_foot_share(),
          .max_slip_fraction = c.max_slip_fraction(),
          .starts = c.starts(),
          .passes = c.passes(),
          .long_seconds = c.long_seconds(),
          .noise = start_noise(c.joint_angle(), c.joint_speed(), c.push_speed(), c.push_at()),
          .goal_trials = c.goal_trials(),
          .goal_reached = c.goal_reached(),
          .goal_radius = c.goal_radius()};
}

}  // namespace evo
