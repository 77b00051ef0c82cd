// RobotWorld's private parts that its source files share: the ODE handles of a world, the
// threading implementation it steps with, and the vector helpers they read bodies with.
#pragma once

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "evo/status.hpp"
#include "sim/world.hpp"

static_assert(sizeof(dReal) == sizeof(double), "evo needs ODE built in double precision");

namespace evo::sim {

namespace detail {

// one self-threaded implementation; freed when its thread and every world bound to it let go
struct StepThreading {
  dThreadingImplementationID impl = nullptr;
  const dThreadingFunctionsInfo* functions = nullptr;

  StepThreading() = default;
  StepThreading(const StepThreading&) = delete;
  StepThreading& operator=(const StepThreading&) = delete;
  ~StepThreading() {
    if (impl != nullptr) dThreadingFreeImplementation(impl);
  }
};

}  // namespace detail

inline bool finite3(const dReal* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// |v| <= bound; false for NaN
inline bool within(const dReal* v, double bound) { return v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= bound * bound; }

// v in the frame whose rotation (body to world) is r: r^T v
inline void to_body_frame(const dReal* r, const dReal* v, double out[3]) {
  for (int j = 0; j < 3; ++j) out[j] = r[0 * 4 + j] * v[0] + r[1 * 4 + j] * v[1] + r[2 * 4 + j] * v[2];
}

// the error of an ODE call on a thread without a ThreadPhysics (ode_process.cpp)
Status no_thread_physics(const char* what);

// one motorised degree of freedom: which joint, which of its axes, the motor's limits
struct MotorDof {
  dJointID joint = nullptr;
  std::size_t joint_index = 0;  // into RobotWorld::State::joints
  bool universal = false;
  int axis = 0;  // 0 or 1 (universal joints)
  double max_speed = 0.0;
  double max_torque = 0.0;  // already scaled by PhysicsParams::torque_scale
  double lo = 0.0, hi = 0.0;  // the joint's limits, rad
};

// every ODE handle and buffer of one world; created once, reused by each episode
struct RobotWorld::State {
  dWorldID world = nullptr;
  dSpaceID space = nullptr;
  dGeomID ground = nullptr;
  dJointGroupID contact_group = nullptr;
  std::vector<dBodyID> bodies;   // model body order
  std::vector<dGeomID> geoms;    // one per body, model body order
  std::vector<Body> initial;     // each body's shape and initial pose (the model's bodies)
  std::vector<dJointID> joints;  // model joint order
  std::vector<MotorDof> dofs;    // DOF order
  std::vector<int> feet;         // body index of each foot
  int torso = 0;
  SensorLayout layout;
  int max_contacts = 1;
  std::vector<dContactGeom> found;  // geoms x max_contacts: the latest contact test
  std::vector<int> found_count;     // per geom
  std::vector<unsigned char> foot_contact;
  std::vector<dJointFeedback> feedback;          // [joints] what each joint applied in the last step
  double torso_up[3] = {0.0, 0.0, 1.0};          // the torso-frame direction that points up at the initial pose
  std::vector<std::vector<int>> dof_side;        // [dofs] the bodies a DOF turns: its joint's side away from the torso
  std::vector<Vec3> dof_axis, dof_anchor;        // [dofs] its axis and its joint's anchor at the initial pose
  std::vector<int> dof_order;                    // DOFs from the farthest from the torso to the nearest
  double lowest = 0.0;                           // the lowest point of the robot at the initial pose, m
  std::shared_ptr<detail::StepThreading> bound;  // the threading implementation the world steps with

  State() = default;
  State(const State&) = delete;
  State& operator=(const State&) = delete;
  // ODE objects go first; the threading implementation (member) after the world that uses it
  ~State() {
    if (contact_group != nullptr) dJointGroupDestroy(contact_group);
    if (space != nullptr) dSpaceDestroy(space);  // destroys its geoms (cleanup mode on)
    if (world != nullptr) dWorldDestroy(world);  // destroys bodies and joints
  }

  // Fills dof_side, dof_order and lowest for `model` (world_build.cpp).
  void describe_sides(const RobotModel& model);

  void bind(const std::shared_ptr<detail::StepThreading>& threading) {
    if (bound == threading) return;
    dWorldSetStepThreadingImplementation(world, threading->functions, threading->impl);
    bound = threading;
  }

  // the bodies' initial pose at rest, as both a fresh world and reset() set it
  void place_bodies() {
    for (std::size_t i = 0; i < bodies.size(); ++i) {
      const Body& b = initial[i];
      dBodySetPosition(bodies[i], b.position.x, b.position.y, b.position.z);
      const dQuaternion q = {b.orientation.w, b.orientation.x, b.orientation.y, b.orientation.z};
      dBodySetQuaternion(bodies[i], q);
      dBodySetLinearVel(bodies[i], 0.0, 0.0, 0.0);
      dBodySetAngularVel(bodies[i], 0.0, 0.0, 0.0);
      dBodySetForce(bodies[i], 0.0, 0.0, 0.0);
      dBodySetTorque(bodies[i], 0.0, 0.0, 0.0);
    }
  }

  void set_motor(const MotorDof& d, double velocity) {
    if (d.universal) {
      dJointSetUniversalParam(d.joint, d.axis == 0 ? dParamVel : dParamVel2, velocity);
    } else {
      dJointSetHingeParam(d.joint, dParamVel, velocity);
    }
  }

  // every robot geom against the ground, in body order: a fixed order keeps the LCP's rows, and so
  // every bit of the result, independent of ODE's space bookkeeping
  void detect_contacts() {
    for (std::size_t g = 0; g < geoms.size(); ++g) {
      found_count[g] = dCollide(geoms[g], ground, max_contacts, &found[g * max_contacts], sizeof(dContactGeom));
    }
    for (std::size_t f = 0; f < feet.size(); ++f) foot_contact[f] = found_count[feet[f]] > 0 ? 1 : 0;
  }

  void clear_contacts() {
    std::fill(found_count.begin(), found_count.end(), 0);
    std::fill(foot_contact.begin(), foot_contact.end(), 0);
  }

  void make_contact_joints(const PhysicsParams& p) {
    dContact c{};
    c.surface.mode = dContactSoftERP | dContactSoftCFM | dContactApprox1;
    c.surface.mu = p.friction;
    c.surface.soft_erp = p.contact_soft_erp;
    c.surface.soft_cfm = p.contact_soft_cfm;
    for (std::size_t g = 0; g < geoms.size(); ++g) {
      for (int k = 0; k < found_count[g]; ++k) {
        c.geom = found[g * max_contacts + k];
        dJointID j = dJointCreateContact(world, contact_group, &c);
        dJointAttach(j, bodies[g], nullptr);
      }
    }
  }

  // every number finite and within what ODE steps safely (a NaN compares false, so it fails too)
  bool finite() const {
    for (dBodyID b : bodies) {
      const dReal* q = dBodyGetQuaternion(b);
      if (!(within(dBodyGetPosition(b), kMaxSafePosition) && within(dBodyGetLinearVel(b), kMaxSafeSpeed) &&
            within(dBodyGetAngularVel(b), kMaxSafeAngularSpeed) && std::isfinite(q[0]) && finite3(q + 1))) {
        return false;
      }
    }
    return true;
  }
};

}  // namespace evo::sim
