// The robot description: robots are data, not code.
//
// A .robot file is line-oriented text, one statement per line (docs/ROBOTS.md):
//
//   robot humanoid
//   body torso box 0.25 0.9 1.0 mass 32 at 0 0 2.1
//   body head sphere 0.188 mass 5 at 0 0 2.79
//   joint neck hinge torso head anchor 0 0 2.6 axis 0 1 0 limits -0.5 0.5 torque 15
//   foot foot_l foot_r
//
// parse_robot() is the one place where a robot is checked: a RobotModel it returns is a tree of
// bodies connected by joints with every value in range, and nothing else in evo re-checks it.
// Units are SI (m, kg, rad, N m, rad/s); the world frame has z up, the ground plane at z = 0 and
// the robot facing +x. Positions, anchors and axes are world coordinates of the initial pose.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "evo/status.hpp"

namespace evo {

// Limits of a robot description, quoted in error messages.
inline constexpr int kMaxBodies = 64;
inline constexpr int kMaxJoints = 64;
inline constexpr int kMaxNameLength = 64;                         // characters of a robot, body or joint name
inline constexpr int kMaxLineLength = 1024;                       // characters of one line, comment included
inline constexpr std::size_t kMaxRobotFileBytes = 1024 * 1024;    // size of a .robot file
inline constexpr double kMaxCoordinate = 100.0;                   // |x|, |y|, |z| of positions and anchors, m
inline constexpr double kMinShapeSize = 1e-3;                     // radius, length or box edge, m
inline constexpr double kMaxShapeSize = 10.0;                     // radius, length or box edge, m
inline constexpr double kMinBodyMass = 1e-3;                      // kg
inline constexpr double kMaxBodyMass = 1000.0;                    // kg
inline constexpr double kMaxMotorTorque = 10000.0;                // N m
inline constexpr double kMaxMotorSpeed = 100.0;                   // rad/s
inline constexpr double kMaxJointAngle = 3.14159265358979323846;  // |limit|, rad (pi)
inline constexpr double kDefaultMotorSpeed = 10.0;                // rad/s, when a joint gives no speed
inline constexpr double kGroundTolerance = 1e-6;                  // m that a body may start below z = 0
inline constexpr double kMinVectorNorm = 1e-9;                    // shorter axes and quaternions are zero
inline constexpr double kPerpendicularTolerance = 1e-6;           // |cos| allowed between universal axes

// A vector in metres or a unit direction, world frame unless said otherwise.
struct Vec3 {
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

// A unit quaternion (w, x, y, z) that rotates body-frame vectors into the world frame.
struct Quat {
  double w = 1.0;
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

// The geometric primitives a body can be.
enum class ShapeKind {
  kSphere,
  kBox,
  kCapsule,
};

// A body's collision and mass geometry, in the body frame (centred on the body's position).
struct Shape {
  ShapeKind kind = ShapeKind::kSphere;
  double radius = 0.0;  // sphere and capsule, m
  double length = 0.0;  // capsule: cylinder length between the two cap centres (ODE's), m
  int axis = 2;         // capsule: body-frame axis of the cylinder, 0 x, 1 y, 2 z
  Vec3 size;            // box: edge lengths along the body-frame x, y, z, m
};

// One rigid body with uniform density.
struct Body {
  std::string name;
  Shape shape;
  double mass = 0.0;  // kg
  Vec3 position;      // centre of the shape at the initial pose, m
  Quat orientation;   // body frame to world frame at the initial pose
  int line = 0;       // line of its statement in the source
};

// How a joint constrains its two bodies.
enum class JointType {
  kHinge,      // 1 DOF: rotation about one axis
  kUniversal,  // 2 DOF: rotation about two perpendicular axes
  kFixed,      // 0 DOF: the bodies move as one
};

// One rotational degree of freedom of a joint and the motor that drives it.
struct JointDof {
  Vec3 axis;                              // unit axis, world frame at the initial pose
  double lo = 0.0;                        // lower angle limit, rad; lo <= 0 (the initial pose) and lo < hi
  double hi = 0.0;                        // upper angle limit, rad; hi >= 0
  double max_torque = 0.0;                // motor torque limit, N m
  double max_speed = kDefaultMotorSpeed;  // motor speed limit, rad/s
};

// A joint between a parent and a child body.
struct Joint {
  std::string name;
  JointType type = JointType::kHinge;
  int parent = 0;              // index into RobotModel::bodies
  int child = 0;               // index into RobotModel::bodies
  Vec3 anchor;                 // world-frame point of rotation at the initial pose, m; unused when fixed
  std::vector<JointDof> dofs;  // 1 for a hinge, 2 for a universal joint, 0 when fixed
  int first_dof = 0;           // index of dofs[0] among all the robot's DOFs (file order)
  int line = 0;                // line of its statement in the source
};

// Offsets into one robot's sensor vector, and its length.
struct SensorLayout {
  int angles = 0;    // dof() joint angles, rad, DOF order
  int rates = 0;     // dof() joint angular rates, rad/s, DOF order
  int gravity = 0;   // 3: unit gravity direction in the torso frame
  int gyro = 0;      // 3: torso angular velocity in the torso frame, rad/s
  int height = 0;    // 1: height of the torso's position above the ground, m
  int contacts = 0;  // one per foot, in foot order: 1 when touching the ground, else 0
  int count = 0;     // total number of sensors
};

// A validated robot: immutable after parse_robot(), shared by every physics worker.
struct RobotModel {
  std::string name;
  std::vector<Body> bodies;
  std::vector<Joint> joints;  // together they connect all bodies into one tree (no loops)
  std::vector<int> feet;      // bodies whose ground contact is sensed, in file order
  int torso = 0;              // body whose orientation, rotation and height are sensed

  // The number of motorised degrees of freedom: the sum over joints of their DOFs.
  int dof() const;

  // The number of controller outputs: one motor per DOF, in DOF order.
  int actuator_count() const { return dof(); }

  // Where each sensor group starts in the sensor vector (2 dof + 7 + feet values).
  SensorLayout sensor_layout() const;

  // The number of controller inputs.
  int sensor_count() const { return sensor_layout().count; }

  // The sum of the body masses, kg.
  double total_mass() const;

  // The mass-weighted mean of the body positions at the initial pose, m.
  Vec3 center_of_mass() const;

  // The index of the body called `name`, or -1.
  int find_body(std::string_view name) const;

  // The index of the joint called `name`, or -1.
  int find_joint(std::string_view name) const;
};

// The lowest world z of a body's shape at its initial pose, m.
double lowest_point(const Body& body);

// Parses and validates robot text; errors read "SOURCE:LINE: what: field = value ...".
Expected<RobotModel> parse_robot(std::string_view text, std::string_view source_name);

// The shipped robot `name` (humanoid, quadruped), compiled into every binary.
Expected<RobotModel> builtin_robot(std::string_view name);

// The text of the shipped robot `name`, or nothing when no robot has that name.
std::optional<std::string_view> builtin_robot_text(std::string_view name);

// The shipped robots' names, "humanoid, quadruped", for messages.
std::string builtin_robot_names();

// Reads and parses a .robot file, naming `path` in its errors.
Expected<RobotModel> load_robot(const std::string& path);

// Whether a walk.robot names a robot file rather than a built-in robot: it contains '/' or ends in ".robot".
inline bool is_robot_path(std::string_view robot) {
  return robot.find('/') != std::string_view::npos || robot.ends_with(".robot");
}

}  // namespace evo
