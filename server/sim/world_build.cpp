// Building a RobotWorld: the ODE world, ground, bodies, joints and motors of a robot model.
#include "sim/world.hpp"

#include <ode/ode.h>

#include <cmath>
#include <memory>
#include <utility>

#include "sim/world_state.hpp"

namespace evo::sim {

namespace {

// geom categories: the robot's geoms are tested against the ground only, never each other
constexpr unsigned long kGroundCategory = 1ul << 0;
constexpr unsigned long kRobotCategory = 1ul << 1;

// the ODE geom and mass of one body; capsules lie along their body-frame axis
dGeomID make_geom(dSpaceID space, const Body& b, dMass* mass) {
  const Shape& s = b.shape;
  switch (s.kind) {
    case ShapeKind::kSphere:
      dMassSetSphereTotal(mass, b.mass, s.radius);
      return dCreateSphere(space, s.radius);
    case ShapeKind::kBox:
      dMassSetBoxTotal(mass, b.mass, s.size.x, s.size.y, s.size.z);
      return dCreateBox(space, s.size.x, s.size.y, s.size.z);
    case ShapeKind::kCapsule:
      dMassSetCapsuleTotal(mass, b.mass, s.axis + 1, s.radius, s.length);
      return dCreateCapsule(space, s.radius, s.length);
  }
  return nullptr;
}

// ODE measures a joint's angle as body 1 relative to body 2 about its axis; evo measures the child
// relative to the parent with the parent as body 1, so each axis is given to ODE negated
void set_hinge_axis(dJointID j, const Vec3& a) { dJointSetHingeAxis(j, -a.x, -a.y, -a.z); }

bool parallel(const dVector3 u, const Vec3& v) {
  const double cx = u[1] * v.z - u[2] * v.y;
  const double cy = u[2] * v.x - u[0] * v.z;
  const double cz = u[0] * v.y - u[1] * v.x;
  return cx * cx + cy * cy + cz * cz < 1e-12;
}

// ODE recomputes a universal joint's frame after each axis it is given and warns when the two axes
// are parallel on the way: order the calls (through a third axis if need be) so that they never are
void set_universal_axes(dJointID j, const Vec3& a1, const Vec3& a2) {
  const Vec3 n1{-a1.x, -a1.y, -a1.z};
  const Vec3 n2{-a2.x, -a2.y, -a2.z};
  dVector3 c1;
  dVector3 c2;
  dJointGetUniversalAxis1(j, c1);
  dJointGetUniversalAxis2(j, c2);
  if (!parallel(c1, n2)) {
    dJointSetUniversalAxis2(j, n2.x, n2.y, n2.z);
  } else if (!parallel(c2, n1)) {
    dJointSetUniversalAxis1(j, n1.x, n1.y, n1.z);
    dJointSetUniversalAxis2(j, n2.x, n2.y, n2.z);
  } else {
    // c1 along a2 and c2 along a1: pass through a1 x a2, perpendicular to both
    const Vec3 t{a1.y * a2.z - a1.z * a2.y, a1.z * a2.x - a1.x * a2.z, a1.x * a2.y - a1.y * a2.x};
    dJointSetUniversalAxis1(j, t.x, t.y, t.z);
    dJointSetUniversalAxis2(j, n2.x, n2.y, n2.z);
  }
  dJointSetUniversalAxis1(j, n1.x, n1.y, n1.z);
}

}  // namespace

Expected<RobotWorld> RobotWorld::create(const RobotModel& model, const PhysicsParams& params) {
  ThreadPhysics* physics = ThreadPhysics::current();
  if (physics == nullptr) return no_thread_physics("RobotWorld::create");

  const std::int64_t messages_before = ode_message_count();
  auto s = std::make_unique<State>();
  s->world = dWorldCreate();
  s->space = dSimpleSpaceCreate(nullptr);
  s->contact_group = dJointGroupCreate(0);
  if (s->world == nullptr || s->space == nullptr || s->contact_group == nullptr) {
    return resource_exhausted("RobotWorld::create: ODE could not allocate a world");
  }
  s->bind(physics->threading());

  // world settings
  dWorldSetGravity(s->world, 0.0, 0.0, -params.gravity);
  dWorldSetERP(s->world, params.world_erp);
  dWorldSetCFM(s->world, params.world_cfm);
  dWorldSetContactMaxCorrectingVel(s->world, params.contact_max_correcting_vel);
  dWorldSetContactSurfaceLayer(s->world, params.contact_surface_layer);
  dWorldSetAutoDisableFlag(s->world, 0);
  if (params.stepper == Stepper::kQuickStep) dWorldSetQuickStepNumIterations(s->world, params.quick_step_iterations);

  // the ground
  s->ground = dCreatePlane(s->space, 0.0, 0.0, 1.0, 0.0);
  dGeomSetCategoryBits(s->ground, kGroundCategory);
  dGeomSetCollideBits(s->ground, kRobotCategory);

  // bodies with their geoms and masses
  s->initial = model.bodies;
  for (const Body& b : model.bodies) {
    dBodyID body = dBodyCreate(s->world);
    dMass mass;
    dMassSetZero(&mass);
    dGeomID geom = make_geom(s->space, b, &mass);
    if (body == nullptr || geom == nullptr)
      return resource_exhausted("RobotWorld::create: ODE could not allocate a body");
    dBodySetMass(body, &mass);
    dGeomSetBody(geom, body);
    // ODE's capsule lies along its geom's z: turn z onto the body's x or y axis
    if (b.shape.kind == ShapeKind::kCapsule && b.shape.axis != 2) {
      dMatrix3 r;
      if (b.shape.axis == 0) {
        dRFromAxisAndAngle(r, 0.0, 1.0, 0.0, M_PI / 2);  // z -> x
      } else {
        dRFromAxisAndAngle(r, 1.0, 0.0, 0.0, -M_PI / 2);  // z -> y
      }
      dGeomSetOffsetRotation(geom, r);
    }
    dGeomSetCategoryBits(geom, kRobotCategory);
    dGeomSetCollideBits(geom, kGroundCategory);
    s->bodies.push_back(body);
    s->geoms.push_back(geom);
  }
  s->place_bodies();

  // joints, attached parent first, with limits and motors; set up in the initial pose, where every angle is 0
  for (const Joint& jm : model.joints) {
    dBodyID parent = s->bodies[jm.parent];
    dBodyID child = s->bodies[jm.child];
    dJointID j = nullptr;
    switch (jm.type) {
      case JointType::kHinge:
        j = dJointCreateHinge(s->world, nullptr);
        break;
      case JointType::kUniversal:
        j = dJointCreateUniversal(s->world, nullptr);
        break;
      case JointType::kFixed:
        j = dJointCreateFixed(s->world, nullptr);
        break;
    }
    if (j == nullptr) return resource_exhausted("RobotWorld::create: ODE could not allocate a joint");
    dJointAttach(j, parent, child);
    if (jm.type == JointType::kHinge) {
      dJointSetHingeAnchor(j, jm.anchor.x, jm.anchor.y, jm.anchor.z);
      set_hinge_axis(j, jm.dofs[0].axis);
    } else if (jm.type == JointType::kUniversal) {
      dJointSetUniversalAnchor(j, jm.anchor.x, jm.anchor.y, jm.anchor.z);
      set_universal_axes(j, jm.dofs[0].axis, jm.dofs[1].axis);
    } else {
      dJointSetFixed(j);
    }
    for (std::size_t k = 0; k < jm.dofs.size(); ++k) {
      const JointDof& d = jm.dofs[k];
      MotorDof m;
      m.joint = j;
      m.joint_index = s->joints.size();
      m.universal = jm.type == JointType::kUniversal;
      m.axis = static_cast<int>(k);
      m.max_speed = d.max_speed;
      m.max_torque = d.max_torque * params.torque_scale;
      m.lo = d.lo;
      m.hi = d.hi;
      // stops (hi first: ODE keeps lo <= hi), the torque limit, and a zero target velocity
      if (m.universal) {
        const bool first = m.axis == 0;
        dJointSetUniversalParam(j, first ? dParamHiStop : dParamHiStop2, d.hi);
        dJointSetUniversalParam(j, first ? dParamLoStop : dParamLoStop2, d.lo);
        dJointSetUniversalParam(j, first ? dParamFMax : dParamFMax2, m.max_torque);
        dJointSetUniversalParam(j, first ? dParamStopERP : dParamStopERP2, params.stop_erp);
        dJointSetUniversalParam(j, first ? dParamStopCFM : dParamStopCFM2, params.stop_cfm);
      } else {
        dJointSetHingeParam(j, dParamHiStop, d.hi);
        dJointSetHingeParam(j, dParamLoStop, d.lo);
        dJointSetHingeParam(j, dParamFMax, m.max_torque);
        dJointSetHingeParam(j, dParamStopERP, params.stop_erp);
        dJointSetHingeParam(j, dParamStopCFM, params.stop_cfm);
      }
      s->set_motor(m, 0.0);
      s->dofs.push_back(m);
    }
    s->joints.push_back(j);
  }

  // sensors and contact buffers
  s->feet = model.feet;
  s->torso = model.torso;
  s->layout = model.sensor_layout();
  s->max_contacts = params.max_contacts;
  s->found.resize(s->geoms.size() * static_cast<std::size_t>(params.max_contacts));
  s->found_count.assign(s->geoms.size(), 0);
  s->foot_contact.assign(s->feet.size(), 0);

  // what the joints applied, for the motors' power
  s->feedback.resize(s->joints.size());
  for (std::size_t j = 0; j < s->joints.size(); ++j) dJointSetFeedback(s->joints[j], &s->feedback[j]);
  // the torso's up, and what each DOF turns when a start is perturbed
  dVector3 up;
  dBodyVectorFromWorld(s->bodies[s->torso], 0.0, 0.0, 1.0, up);
  for (int k = 0; k < 3; ++k) s->torso_up[k] = up[k];
  s->describe_sides(model);

  RobotWorld w(std::move(s), params);
  w.reset();
  w.ode_messages_ = ode_message_count() - messages_before;
  return w;
}

RobotWorld::RobotWorld(std::unique_ptr<State> state, const PhysicsParams& params)
    : s_(std::move(state)), params_(params) {}

RobotWorld::RobotWorld(RobotWorld&&) noexcept = default;
RobotWorld& RobotWorld::operator=(RobotWorld&&) noexcept = default;
RobotWorld::~RobotWorld() = default;

// For every DOF, the bodies it turns (its joint's side away from the torso), and an order of the DOFs
// from the farthest from the torso to the nearest (a universal joint's second axis before its first), in
// which turning each side about its joint's initial axis composes into the pose of the turned angles.
void RobotWorld::State::describe_sides(const RobotModel& model) {
  const std::size_t n = model.bodies.size();
  // the tree from the torso: each body's parent body and depth
  std::vector<int> up(n, -1), depth(n, -1), queue{model.torso};
  depth[static_cast<std::size_t>(model.torso)] = 0;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int b = queue[head];
    for (const Joint& j : model.joints) {
      const int other = j.parent == b ? j.child : j.child == b ? j.parent : -1;
      if (other < 0 || depth[static_cast<std::size_t>(other)] >= 0) continue;
      depth[static_cast<std::size_t>(other)] = depth[static_cast<std::size_t>(b)] + 1;
      up[static_cast<std::size_t>(other)] = b;
      queue.push_back(other);
    }
  }
  std::vector<int> dof_depth;
  for (const Joint& j : model.joints) {
    const int far =
        depth[static_cast<std::size_t>(j.child)] > depth[static_cast<std::size_t>(j.parent)] ? j.child : j.parent;
    std::vector<int> side;
    for (std::size_t b = 0; b < n; ++b) {
      int a = static_cast<int>(b);
      while (a >= 0 && a != far) a = up[static_cast<std::size_t>(a)];
      if (a == far) side.push_back(static_cast<int>(b));
    }
    for (std::size_t k = 0; k < j.dofs.size(); ++k) {
      dof_side.push_back(side);
      dof_axis.push_back(j.dofs[k].axis);
      dof_anchor.push_back(j.anchor);
      dof_depth.push_back(2 * depth[static_cast<std::size_t>(far)] + static_cast<int>(k));
    }
  }
  dof_order.resize(dof_depth.size());
  for (std::size_t d = 0; d < dof_depth.size(); ++d) dof_order[d] = static_cast<int>(d);
  std::stable_sort(dof_order.begin(), dof_order.end(), [&](int a, int b) {
    return dof_depth[static_cast<std::size_t>(a)] > dof_depth[static_cast<std::size_t>(b)];
  });
  lowest = lowest_point(model.bodies.front());
  for (const Body& b : model.bodies) lowest = std::min(lowest, lowest_point(b));
}

}  // namespace evo::sim
