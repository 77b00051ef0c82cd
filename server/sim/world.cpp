#include "sim/world.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <utility>
#include <vector>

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

namespace {

// geom categories: the robot's geoms are tested against the ground only, never each other
constexpr unsigned long kGroundCategory = 1ul << 0;
constexpr unsigned long kRobotCategory = 1ul << 1;

// the process-wide ODE state and the calling thread's
std::atomic<bool> g_ode_ready{false};
thread_local ThreadPhysics* t_physics = nullptr;
thread_local std::int64_t t_messages = 0;
thread_local char t_last_message[512] = "";

std::string num(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// ODE's warnings (dMessage) return normally: count them and keep the text for the caller
void on_ode_message(int errnum, const char* msg, va_list ap) {
  ++t_messages;
  const int n = std::snprintf(t_last_message, sizeof t_last_message, "ODE message %d: ", errnum);
  if (n > 0 && static_cast<std::size_t>(n) < sizeof t_last_message) {
    std::vsnprintf(t_last_message + n, sizeof t_last_message - static_cast<std::size_t>(n), msg, ap);
  }
}

// dError and dDebug are fatal in ODE (exit(1) and abort() follow the handler): say so on stderr
void on_ode_error(int errnum, const char* msg, va_list ap) {
  std::fprintf(stderr, "evo::sim: fatal ODE error %d: ", errnum);
  std::vfprintf(stderr, msg, ap);
  std::fprintf(stderr, " (ODE exits the process now)\n");
  std::fflush(stderr);
}

void on_ode_debug(int errnum, const char* msg, va_list ap) {
  std::fprintf(stderr, "evo::sim: ODE internal assertion %d: ", errnum);
  std::vfprintf(stderr, msg, ap);
  std::fprintf(stderr, " (ODE aborts the process now)\n");
  std::fflush(stderr);
}

Status no_thread_physics(const char* what) {
  return failed_precondition(std::string(what) +
                             ": this thread has no evo::sim::ThreadPhysics (construct one before any ODE call)");
}

// "field = value is out of range: must be in [lo, hi] unit", or ok
Status check_range(const char* field, double v, double lo, double hi, bool lo_open, const char* unit) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (ok) return Status::ok();
  std::string s = std::string("physics ") + field + " = " + num(v) + " is out of range: must be in " +
                  (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + "]";
  if (unit[0] != '\0') s.append(" ").append(unit);
  return invalid_argument(std::move(s));
}

Status check_int(const char* field, int v, int lo, int hi, const char* why) {
  if (v >= lo && v <= hi) return Status::ok();
  return invalid_argument(std::string("physics ") + field + " = " + std::to_string(v) +
                          " is out of range: must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" +
                          why);
}

bool finite3(const dReal* v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

// |v| <= bound; false for NaN
bool within(const dReal* v, double bound) { return v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= bound * bound; }

// v in the frame whose rotation (body to world) is r: r^T v
void to_body_frame(const dReal* r, const dReal* v, double out[3]) {
  for (int j = 0; j < 3; ++j) out[j] = r[0 * 4 + j] * v[0] + r[1 * 4 + j] * v[1] + r[2 * 4 + j] * v[2];
}

}  // namespace

Status init_ode_process() {
  static std::once_flag once;
  static Status result;
  std::call_once(once, [] {
    if (dInitODE2(0) == 0) {
      result = internal_error("dInitODE2 failed: ODE could not initialise");
      return;
    }
    if (dCheckConfiguration("ODE_double_precision") == 0) {
      result = internal_error(std::string("ODE is not built in double precision: ") + dGetConfiguration());
      return;
    }
    dSetMessageHandler(on_ode_message);
    dSetErrorHandler(on_ode_error);
    dSetDebugHandler(on_ode_debug);
    g_ode_ready.store(true, std::memory_order_release);
  });
  return result;
}

std::int64_t ode_message_count() { return t_messages; }

std::string last_ode_message() { return t_last_message; }

ThreadPhysics::ThreadPhysics() {
  if (!g_ode_ready.load(std::memory_order_acquire)) {
    status_ = failed_precondition("ThreadPhysics: call evo::sim::init_ode_process() first");
    return;
  }
  if (t_physics != nullptr) {
    status_ = failed_precondition("ThreadPhysics: this thread already has one");
    return;
  }
  if (dAllocateODEDataForThread(dAllocateMaskAll) == 0) {
    status_ = resource_exhausted("ThreadPhysics: dAllocateODEDataForThread failed");
    return;
  }
  auto threading = std::make_shared<detail::StepThreading>();
  threading->impl = dThreadingAllocateSelfThreadedImplementation();
  if (threading->impl == nullptr) {
    status_ = resource_exhausted("ThreadPhysics: dThreadingAllocateSelfThreadedImplementation failed");
    return;
  }
  threading->functions = dThreadingImplementationGetFunctions(threading->impl);
  threading_ = std::move(threading);
  t_physics = this;
  registered_ = true;
}

// with dInitODE2(0) ODE frees a thread's data itself: dCleanupODEAllDataForThread must not be called
ThreadPhysics::~ThreadPhysics() {
  if (registered_) t_physics = nullptr;
}

ThreadPhysics* ThreadPhysics::current() { return t_physics; }

Status validate(const PhysicsParams& p) {
  EVO_RETURN_IF_ERROR(check_range("dt", p.dt, 0.0, kMaxTimeStep, true, "s"));
  if (p.stepper != Stepper::kWorldStep && p.stepper != Stepper::kQuickStep) {
    return invalid_argument("physics stepper = " + std::to_string(static_cast<int>(p.stepper)) +
                            " is not a known stepper: must be kWorldStep or kQuickStep");
  }
  if (p.stepper == Stepper::kQuickStep) {
    EVO_RETURN_IF_ERROR(check_int("quick_step_iterations", p.quick_step_iterations, 1,
                                  kMaxDeterministicQuickStepIterations,
                                  " (more iterations shuffle constraints with ODE's process-wide random seed, so "
                                  "results would depend on thread interleaving)"));
  }
  EVO_RETURN_IF_ERROR(check_range("gravity", p.gravity, 0.0, kMaxGravity, false, "m/s^2"));
  EVO_RETURN_IF_ERROR(check_range("world_erp", p.world_erp, 0.0, 1.0, false, ""));
  EVO_RETURN_IF_ERROR(check_range("world_cfm", p.world_cfm, 0.0, 1.0, false, ""));
  EVO_RETURN_IF_ERROR(check_range("stop_erp", p.stop_erp, 0.0, 1.0, false, ""));
  EVO_RETURN_IF_ERROR(check_range("stop_cfm", p.stop_cfm, 0.0, 1.0, false, ""));
  EVO_RETURN_IF_ERROR(check_range("contact_soft_erp", p.contact_soft_erp, 0.0, 1.0, false, ""));
  EVO_RETURN_IF_ERROR(check_range("contact_soft_cfm", p.contact_soft_cfm, 0.0, 1.0, false, ""));
  EVO_RETURN_IF_ERROR(check_range("friction", p.friction, 0.0, kMaxFriction, false, ""));
  EVO_RETURN_IF_ERROR(
      check_range("contact_max_correcting_vel", p.contact_max_correcting_vel, 0.0, kMaxCorrectingVel, true, "m/s"));
  EVO_RETURN_IF_ERROR(check_range("contact_surface_layer", p.contact_surface_layer, 0.0, kMaxSurfaceLayer, false, "m"));
  EVO_RETURN_IF_ERROR(check_int("max_contacts", p.max_contacts, 1, kMaxContactsPerPair, ""));
  EVO_RETURN_IF_ERROR(check_range("torque_scale", p.torque_scale, 0.0, kMaxTorqueScale, false, ""));
  return Status::ok();
}

// one motorised degree of freedom: which joint, which of its axes, the motor's limits
struct MotorDof {
  dJointID joint = nullptr;
  bool universal = false;
  int axis = 0;  // 0 or 1 (universal joints)
  double max_speed = 0.0;
  double max_torque = 0.0;  // already scaled by PhysicsParams::torque_scale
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

namespace {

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
  EVO_RETURN_IF_ERROR(validate(params));
  ThreadPhysics* physics = ThreadPhysics::current();
  if (physics == nullptr) return no_thread_physics("RobotWorld::create");

  const std::int64_t messages_before = t_messages;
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
      m.universal = jm.type == JointType::kUniversal;
      m.axis = static_cast<int>(k);
      m.max_speed = d.max_speed;
      m.max_torque = d.max_torque * params.torque_scale;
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

  RobotWorld w(std::move(s), params);
  w.reset();
  w.ode_messages_ = t_messages - messages_before;
  return w;
}

RobotWorld::RobotWorld(std::unique_ptr<State> state, const PhysicsParams& params)
    : s_(std::move(state)), params_(params) {}

RobotWorld::RobotWorld(RobotWorld&&) noexcept = default;
RobotWorld& RobotWorld::operator=(RobotWorld&&) noexcept = default;
RobotWorld::~RobotWorld() = default;

void RobotWorld::reset() {
  dJointGroupEmpty(s_->contact_group);
  s_->place_bodies();
  for (const MotorDof& d : s_->dofs) s_->set_motor(d, 0.0);
  steps_ = 0;
  s_->detect_contacts();
}

Status RobotWorld::read_sensors(std::span<float> out) const {
  const SensorLayout& l = s_->layout;
  if (out.size() != static_cast<std::size_t>(l.count)) {
    return invalid_argument("read_sensors: " + std::to_string(out.size()) + " floats given, the robot has " +
                            std::to_string(l.count) + " sensors");
  }
  // joint angles and rates, DOF order
  for (std::size_t i = 0; i < s_->dofs.size(); ++i) {
    const MotorDof& d = s_->dofs[i];
    double angle = 0.0;
    double rate = 0.0;
    if (d.universal) {
      double a1 = 0.0;
      double a2 = 0.0;
      dJointGetUniversalAngles(d.joint, &a1, &a2);
      angle = d.axis == 0 ? a1 : a2;
      rate = d.axis == 0 ? dJointGetUniversalAngle1Rate(d.joint) : dJointGetUniversalAngle2Rate(d.joint);
    } else {
      angle = dJointGetHingeAngle(d.joint);
      rate = dJointGetHingeAngleRate(d.joint);
    }
    out[l.angles + i] = static_cast<float>(angle);
    out[l.rates + i] = static_cast<float>(rate);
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
  if (actions.size() != s_->dofs.size()) {
    return invalid_argument("apply_actions: " + std::to_string(actions.size()) + " floats given, the robot has " +
                            std::to_string(s_->dofs.size()) + " actuators");
  }
  for (std::size_t i = 0; i < actions.size(); ++i) {
    const float a = std::isnan(actions[i]) ? 0.0f : std::clamp(actions[i], -1.0f, 1.0f);
    s_->set_motor(s_->dofs[i], static_cast<double>(a) * s_->dofs[i].max_speed);
  }
  return Status::ok();
}

Status RobotWorld::step() {
  ThreadPhysics* physics = ThreadPhysics::current();
  if (physics == nullptr) return no_thread_physics("RobotWorld::step");
  s_->bind(physics->threading());
  // a blown-up world stays as it is: ODE aborts on some non-finite or huge states (docs/PHYSICS.md)
  if (!s_->finite()) return Status::ok();

  const std::int64_t messages_before = t_messages;
  s_->make_contact_joints(params_);
  const int stepped = params_.stepper == Stepper::kWorldStep ? dWorldStep(s_->world, params_.dt)
                                                             : dWorldQuickStep(s_->world, params_.dt);
  dJointGroupEmpty(s_->contact_group);
  ++steps_;
  if (s_->finite()) {
    s_->detect_contacts();
  } else {
    s_->clear_contacts();
  }
  ode_messages_ += t_messages - messages_before;
  if (stepped == 0) return resource_exhausted("RobotWorld::step: ODE could not allocate its step memory");
  return Status::ok();
}

Vec3 RobotWorld::torso_position() const {
  const dReal* p = dBodyGetPosition(s_->bodies[s_->torso]);
  return {p[0], p[1], p[2]};
}

Vec3 RobotWorld::torso_frame(const Vec3& world) const {
  dVector3 local;
  dBodyVectorFromWorld(s_->bodies[s_->torso], world.x, world.y, world.z, local);
  return {local[0], local[1], local[2]};
}

bool RobotWorld::finite() const { return s_->finite(); }

double RobotWorld::max_linear_speed() const {
  double fastest = 0.0;
  for (dBodyID b : s_->bodies) {
    const dReal* v = dBodyGetLinearVel(b);
    const double speed = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(speed <= fastest)) fastest = speed;  // NaN propagates
  }
  return fastest;
}

double RobotWorld::total_energy() const {
  double e = 0.0;
  for (dBodyID b : s_->bodies) {
    dMass m;
    dBodyGetMass(b, &m);
    const dReal* v = dBodyGetLinearVel(b);
    double w[3];
    to_body_frame(dBodyGetRotation(b), dBodyGetAngularVel(b), w);
    // 1/2 m v^2 + 1/2 w^T I w (body frame) + m g z
    double rot = 0.0;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) rot += w[i] * m.I[i * 4 + j] * w[j];
    }
    e += 0.5 * m.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 0.5 * rot +
         m.mass * params_.gravity * dBodyGetPosition(b)[2];
  }
  return e;
}

BodyState RobotWorld::body_state(int body) const {
  dBodyID b = s_->bodies.at(static_cast<std::size_t>(body));
  const dReal* p = dBodyGetPosition(b);
  const dReal* q = dBodyGetQuaternion(b);
  const dReal* v = dBodyGetLinearVel(b);
  const dReal* w = dBodyGetAngularVel(b);
  return {{p[0], p[1], p[2]}, {q[0], q[1], q[2], q[3]}, {v[0], v[1], v[2]}, {w[0], w[1], w[2]}};
}

void RobotWorld::set_body_velocity(int body, const Vec3& linear, const Vec3& angular) {
  dBodyID b = s_->bodies.at(static_cast<std::size_t>(body));
  dBodySetLinearVel(b, linear.x, linear.y, linear.z);
  dBodySetAngularVel(b, angular.x, angular.y, angular.z);
}

bool RobotWorld::foot_contact(int foot) const { return s_->foot_contact.at(static_cast<std::size_t>(foot)) != 0; }

int RobotWorld::body_count() const { return static_cast<int>(s_->bodies.size()); }

int RobotWorld::joint_count() const { return static_cast<int>(s_->joints.size()); }

int RobotWorld::dof() const { return static_cast<int>(s_->dofs.size()); }

double RobotWorld::total_mass() const {
  double total = 0.0;
  for (dBodyID b : s_->bodies) {
    dMass m;
    dBodyGetMass(b, &m);
    total += m.mass;
  }
  return total;
}

}  // namespace evo::sim
