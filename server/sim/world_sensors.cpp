// A RobotWorld's sensors and actions: what the controller reads and what it commands.
#include "sim/world.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "sim/world_state.hpp"

namespace evo::sim {

namespace {

// A motor's joint angle and rate, rad and rad/s.
struct DofState {
  double angle;
  double rate;
};

DofState dof_state(const MotorDof& d) {
  if (d.universal) {
    double a1 = 0.0;
    double a2 = 0.0;
    dJointGetUniversalAngles(d.joint, &a1, &a2);
    return {d.axis == 0 ? a1 : a2,
            d.axis == 0 ? dJointGetUniversalAngle1Rate(d.joint) : dJointGetUniversalAngle2Rate(d.joint)};
  }
  return {dJointGetHingeAngle(d.joint), dJointGetHingeAngleRate(d.joint)};
}

float action_value(float a) { return std::isnan(a) ? 0.0f : std::clamp(a, -1.0f, 1.0f); }

}  // namespace

Status RobotWorld::read_sensors(std::span<float> out) const {
  const SensorLayout& l = s_->layout;
  if (out.size() != static_cast<std::size_t>(l.count)) {
    return invalid_argument("read_sensors: " + std::to_string(out.size()) + " floats given, the robot has " +
                            std::to_string(l.count) + " sensors");
  }
  // joint angles and rates, DOF order
  for (std::size_t i = 0; i < s_->dofs.size(); ++i) {
    const DofState d = dof_state(s_->dofs[i]);
    out[l.angles + i] = static_cast<float>(d.angle);
    out[l.rates + i] = static_cast<float>(d.rate);
  }
  // torso: gravity direction (world -z) and angular velocity, both in the torso frame; height
  dBodyID torso = s_->bodies[s_->torso];
  const dReal* r = dBodyGetRotation(torso);
  out[l.gravity + 0] = static_cast<float>(-r[8]);
  out[l.gravity + 1] = static_cast<float>(-r[9]);
  out[l.gravity + 2] = static_cast<float>(-r[10]);
  double gyro[3];
  to_body_frame(r, dBodyGetAngularVel(torso), gyro);
  for (int k = 0; k < 3; ++k) out[l.gyro + k] = static_cast<float>(gyro[k]);
  out[l.height] = static_cast<float>(dBodyGetPosition(torso)[2]);
  // foot contacts at the latest contact test
  for (std::size_t f = 0; f < s_->foot_contact.size(); ++f) out[l.contacts + f] = s_->foot_contact[f];
  return Status::ok();
}

Status RobotWorld::apply_actions(std::span<const float> actions) {
  if (actions.size() != s_->dofs.size()) return wrong_action_count(actions.size());
  for (std::size_t i = 0; i < actions.size(); ++i) {
    s_->set_motor(s_->dofs[i], static_cast<double>(action_value(actions[i])) * s_->dofs[i].max_speed);
  }
  return Status::ok();
}

Status RobotWorld::apply_position_targets(std::span<const float> actions, double position_gain) {
  if (actions.size() != s_->dofs.size()) return wrong_action_count(actions.size());
  for (std::size_t i = 0; i < actions.size(); ++i) {
    const MotorDof& d = s_->dofs[i];
    const double a = action_value(actions[i]);
    const double target = a >= 0.0 ? a * d.hi : -a * d.lo;
    const double speed = position_gain * (target - dof_state(d).angle);
    s_->set_motor(d, std::clamp(speed, -d.max_speed, d.max_speed));
  }
  return Status::ok();
}

Status RobotWorld::wrong_action_count(std::size_t given) const {
  return invalid_argument("apply_actions: " + std::to_string(given) + " floats given, the robot has " +
                          std::to_string(s_->dofs.size()) + " actuators");
}

}  // namespace evo::sim
