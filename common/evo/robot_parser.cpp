// The .robot parser: statements read into a RobotModel and checked as a whole, from text or a file.
#include "evo/robot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numeric>
#include <span>
#include <system_error>

namespace evo {
namespace {

// the shortest text that reads back as the same double
std::string num(double v) { return fmt::format("{}", v); }

// "(x, y, z)", built by appending (GCC 12 warns falsely about "(" + std::string)
std::string vec_text(const Vec3& v) {
  std::string s = "(";
  s.append(num(v.x)).append(", ").append(num(v.y)).append(", ").append(num(v.z)).append(")");
  return s;
}

bool is_name(std::string_view s) {
  if (s.empty() || s.size() > static_cast<std::size_t>(kMaxNameLength)) return false;
  const auto word_char = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
  };
  if (s[0] >= '0' && s[0] <= '9') return false;
  return std::all_of(s.begin(), s.end(), word_char);
}

// a token as messages show it: itself when it is a word or a number of at most kMaxNameLength
// characters, else only its length, so that an error never repeats the contents of a file that
// is not robot text (a path that names some other file) nor control characters
std::string shown(std::string_view token) {
  const auto plain_char = [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == '+' || c == '-';
  };
  if (token.size() <= static_cast<std::size_t>(kMaxNameLength) && std::all_of(token.begin(), token.end(), plain_char)) {
    return std::string(token);
  }
  return fmt::format("[{} bytes, not shown]", token.size());
}

// a token that the user meant as a number, even if it is not a valid one ("1.2.3", "-x")
bool looks_numeric(std::string_view s) {
  if (s.empty()) return false;
  const char c = s[0];
  if ((c >= '0' && c <= '9') || c == '.') return true;
  if ((c == '-' || c == '+') && s.size() > 1) return true;
  return s == "nan" || s == "inf" || s == "infinity" || s == "NaN" || s == "Inf";
}

// one named field of a statement: `mass 5`, `at 0 0 1`, `axis z`
struct FieldSpec {
  std::string_view name;
  int count;                // numbers it takes; 0: it takes one word
  std::string_view values;  // what the values are, for messages
  bool required;
};

struct FieldValue {
  bool present = false;
  std::vector<double> numbers;
  std::string_view word;
};

// the fields of each statement that takes named fields
constexpr FieldSpec kBodyPlacement[] = {
    {"mass", 1, "kg", true},
    {"at", 3, "x y z, m", true},
    {"quat", 4, "w x y z", false},
};
constexpr FieldSpec kCapsuleFields[] = {
    {"radius", 1, "m", true}, {"length", 1, "m", true},    {"axis", 0, "x, y or z", false},
    {"mass", 1, "kg", true},  {"at", 3, "x y z, m", true}, {"quat", 4, "w x y z", false},
};
constexpr FieldSpec kHingeFields[] = {
    {"anchor", 3, "x y z, m", true}, {"axis", 3, "x y z", true},   {"limits", 2, "lo hi, rad", true},
    {"torque", 1, "N m", true},      {"speed", 1, "rad/s", false},
};
constexpr FieldSpec kUniversalFields[] = {
    {"anchor", 3, "x y z, m", true},
    {"axes", 6, "x1 y1 z1 x2 y2 z2", true},
    {"limits", 4, "lo1 hi1 lo2 hi2, rad", true},
    {"torque", 2, "torque1 torque2, N m", true},
    {"speed", 2, "speed1 speed2, rad/s", false},
};

std::string field_list(std::span<const FieldSpec> specs) {
  std::string s;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (i > 0) s += i + 1 == specs.size() ? " or " : ", ";
    s += specs[i].name;
  }
  return s;
}

int find_spec(std::span<const FieldSpec> specs, std::string_view name) {
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

// union-find over body indices, for the tree check
int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

// reads statements one line at a time into a model; finish() resolves names and checks the whole
class Parser {
 public:
  explicit Parser(std::string_view source) : source_(source) {}

  Status statement(int line, std::span<const std::string_view> tokens);
  Expected<RobotModel> finish(int last_line);

  Status error(int line, const std::string& what) const {
    return invalid_argument(std::string(source_) + ":" + std::to_string(line) + ": " + what);
  }

 private:
  Status robot_statement(int line, std::span<const std::string_view> t);
  Status body_statement(int line, std::span<const std::string_view> t);
  Status joint_statement(int line, std::span<const std::string_view> t);
  Status torso_statement(int line, std::span<const std::string_view> t);
  Status foot_statement(int line, std::span<const std::string_view> t);

  Status number(int line, const std::string& subject, std::string_view field, std::string_view token,
                double& out) const;
  Status read_fields(int line, const std::string& subject, std::span<const std::string_view> t, std::size_t pos,
                     std::string_view after, std::span<const FieldSpec> specs, std::vector<FieldValue>& out) const;
  Status check_in(int line, const std::string& subject, const std::string& field, double v, double lo, bool lo_open,
                  double hi, const char* unit) const;
  Status unit_vector(int line, const std::string& subject, const std::string& field, const std::vector<double>& v,
                     std::size_t at, Vec3& out) const;
  Status position(int line, const std::string& subject, const std::string& field, const std::vector<double>& v,
                  Vec3& out) const;

  // a name and the line that used it, resolved against the bodies in finish()
  struct Reference {
    std::string name;
    int line = 0;
  };

  std::string_view source_;
  RobotModel model_;
  int robot_line_ = 0;
  Reference torso_;
  std::vector<Reference> feet_;
  std::vector<std::array<Reference, 2>> joint_bodies_;  // parent, child of each joint
  int dof_ = 0;
};

Status Parser::number(int line, const std::string& subject, std::string_view field, std::string_view token,
                      double& out) const {
  std::string_view digits = token;
  if (digits.size() > 1 && digits[0] == '+') digits.remove_prefix(1);
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), out);
  if (r.ec == std::errc::invalid_argument || r.ptr != digits.data() + digits.size()) {
    return error(line, subject + ": " + std::string(field) + ": '" + shown(token) + "' is not a number");
  }
  if (r.ec == std::errc::result_out_of_range) {
    return error(line,
                 subject + ": " + std::string(field) + " = " + shown(token) + " is outside the range of a double");
  }
  if (!std::isfinite(out)) {
    return error(line, subject + ": " + std::string(field) + " = " + shown(token) + " is not finite");
  }
  return Status::ok();
}

Status Parser::read_fields(int line, const std::string& subject, std::span<const std::string_view> t, std::size_t pos,
                           std::string_view after, std::span<const FieldSpec> specs,
                           std::vector<FieldValue>& out) const {
  out.assign(specs.size(), FieldValue{});
  std::string last(after);
  while (pos < t.size()) {
    // a field name, then its values
    const int i = find_spec(specs, t[pos]);
    if (i < 0) {
      if (looks_numeric(t[pos])) {
        return error(line, subject + ": extra value '" + shown(t[pos]) + "' after " + last);
      }
      if (specs.empty()) {
        return error(line, subject + ": unknown field '" + shown(t[pos]) + "': this statement takes none");
      }
      return error(line, subject + ": unknown field '" + shown(t[pos]) + "': expected " + field_list(specs));
    }
    const FieldSpec& spec = specs[i];
    FieldValue& value = out[i];
    if (value.present) return error(line, subject + ": field " + std::string(spec.name) + " is given twice");
    value.present = true;
    ++pos;
    const int wanted = spec.count == 0 ? 1 : spec.count;
    for (int k = 0; k < wanted; ++k) {
      if (pos >= t.size() || find_spec(specs, t[pos]) >= 0) {
        return error(line, subject + ": " + std::string(spec.name) + " needs " + std::to_string(wanted) +
                               (wanted == 1 ? " value (" : " values (") + std::string(spec.values) + "), found " +
                               std::to_string(k));
      }
      if (spec.count == 0) {
        value.word = t[pos];
      } else {
        double v = 0.0;
        EVO_RETURN_IF_ERROR(number(line, subject, spec.name, t[pos], v));
        value.numbers.push_back(v);
      }
      ++pos;
    }
    last = std::string(spec.name) + " (which takes " + std::to_string(wanted) + ")";
  }
  // every required field is there
  for (std::size_t i = 0; i < specs.size(); ++i) {
    if (specs[i].required && !out[i].present) {
      return error(
          line, subject + ": missing field " + std::string(specs[i].name) + " (" + std::string(specs[i].values) + ")");
    }
  }
  return Status::ok();
}

Status Parser::check_in(int line, const std::string& subject, const std::string& field, double v, double lo,
                        bool lo_open, double hi, const char* unit) const {
  const bool ok = (lo_open ? v > lo : v >= lo) && v <= hi;
  if (ok) return Status::ok();
  return error(line, subject + ": " + field + " = " + num(v) + " is out of range: must be in " + (lo_open ? "(" : "[") +
                         num(lo) + ", " + num(hi) + "] " + unit);
}

Status Parser::unit_vector(int line, const std::string& subject, const std::string& field, const std::vector<double>& v,
                           std::size_t at, Vec3& out) const {
  // scale by the largest component first so that no square overflows
  const double m = std::max({std::fabs(v[at]), std::fabs(v[at + 1]), std::fabs(v[at + 2])});
  const Vec3 given{v[at], v[at + 1], v[at + 2]};
  if (m > 0.0) {
    const double x = v[at] / m, y = v[at + 1] / m, z = v[at + 2] / m;
    const double s = std::sqrt(x * x + y * y + z * z);
    if (m * s >= kMinVectorNorm) {
      out = {x / s, y / s, z / s};
      return Status::ok();
    }
  }
  return error(line, subject + ": " + field + " = " + vec_text(given) + " is zero: its length must be at least " +
                         num(kMinVectorNorm));
}

Status Parser::position(int line, const std::string& subject, const std::string& field, const std::vector<double>& v,
                        Vec3& out) const {
  static constexpr const char* kComponent[] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    EVO_RETURN_IF_ERROR(
        check_in(line, subject, field + " " + kComponent[k], v[k], -kMaxCoordinate, false, kMaxCoordinate, "m"));
  }
  out = {v[0], v[1], v[2]};
  return Status::ok();
}

Status Parser::statement(int line, std::span<const std::string_view> t) {
  const std::string_view keyword = t[0];
  if (keyword == "robot") return robot_statement(line, t);
  if (keyword == "body") return body_statement(line, t);
  if (keyword == "joint") return joint_statement(line, t);
  if (keyword == "torso") return torso_statement(line, t);
  if (keyword == "foot") return foot_statement(line, t);
  return error(line, "unknown statement '" + shown(keyword) + "': expected robot, body, joint, torso or foot");
}

Status Parser::robot_statement(int line, std::span<const std::string_view> t) {
  if (robot_line_ != 0) return error(line, "robot: given twice (first on line " + std::to_string(robot_line_) + ")");
  if (t.size() < 2) return error(line, "robot: missing the robot's name");
  if (t.size() > 2) return error(line, "robot: extra value '" + shown(t[2]) + "' after the name");
  if (!is_name(t[1])) {
    return error(line, "robot: name '" + shown(t[1]) + "' must be 1 to " + std::to_string(kMaxNameLength) +
                           " letters, digits or '_', not starting with a digit");
  }
  model_.name = std::string(t[1]);
  robot_line_ = line;
  return Status::ok();
}

Status Parser::body_statement(int line, std::span<const std::string_view> t) {
  if (t.size() < 2) return error(line, "body: missing the body's name");
  const std::string name(t[1]);
  const std::string subject = "body " + shown(name);
  if (!is_name(name)) {
    return error(line, subject + ": name must be 1 to " + std::to_string(kMaxNameLength) +
                           " letters, digits or '_', not starting with a digit");
  }
  if (const int other = model_.find_body(name); other >= 0) {
    return error(line,
                 subject + ": name is already used by the body on line " + std::to_string(model_.bodies[other].line));
  }
  if (static_cast<int>(model_.bodies.size()) >= kMaxBodies) {
    return error(line, subject + ": too many bodies: at most " + std::to_string(kMaxBodies));
  }
  if (t.size() < 3) return error(line, subject + ": missing the shape: sphere, box or capsule");

  Body body;
  body.name = name;
  body.line = line;
  std::vector<FieldValue> f;
  const std::string_view shape = t[2];
  const FieldValue* mass = nullptr;
  const FieldValue* at = nullptr;
  const FieldValue* quat = nullptr;
  if (shape == "sphere" || shape == "box") {
    // positional sizes right after the shape word
    const bool sphere = shape == "sphere";
    const int count = sphere ? 1 : 3;
    const std::string field = sphere ? "radius" : "size";
    std::array<double, 3> v{};
    for (int k = 0; k < count; ++k) {
      const std::size_t pos = 3 + static_cast<std::size_t>(k);
      if (pos >= t.size() || find_spec(kBodyPlacement, t[pos]) >= 0) {
        return error(line, subject + ": " + std::string(shape) + " needs " + std::to_string(count) +
                               (sphere ? " value (radius, m)" : " values (size x y z, m)") + ", found " +
                               std::to_string(k));
      }
      EVO_RETURN_IF_ERROR(number(line, subject, field, t[pos], v[k]));
      static constexpr const char* kComponent[] = {" x", " y", " z"};
      EVO_RETURN_IF_ERROR(check_in(line, subject, sphere ? field : field + kComponent[k], v[k], kMinShapeSize, false,
                                   kMaxShapeSize, "m"));
    }
    body.shape.kind = sphere ? ShapeKind::kSphere : ShapeKind::kBox;
    if (sphere) {
      body.shape.radius = v[0];
    } else {
      body.shape.size = {v[0], v[1], v[2]};
    }
    EVO_RETURN_IF_ERROR(read_fields(line, subject, t, 3 + static_cast<std::size_t>(count),
                                    sphere ? "the sphere radius" : "the box size", kBodyPlacement, f));
    mass = &f[0];
    at = &f[1];
    quat = &f[2];
  } else if (shape == "capsule") {
    EVO_RETURN_IF_ERROR(read_fields(line, subject, t, 3, "the shape", kCapsuleFields, f));
    body.shape.kind = ShapeKind::kCapsule;
    body.shape.radius = f[0].numbers[0];
    body.shape.length = f[1].numbers[0];
    EVO_RETURN_IF_ERROR(check_in(line, subject, "radius", body.shape.radius, kMinShapeSize, false, kMaxShapeSize, "m"));
    EVO_RETURN_IF_ERROR(check_in(line, subject, "length", body.shape.length, kMinShapeSize, false, kMaxShapeSize, "m"));
    if (f[2].present) {
      const std::string_view a = f[2].word;
      if (a != "x" && a != "y" && a != "z") {
        return error(line, subject + ": axis = " + shown(a) + " is not an axis: must be x, y or z");
      }
      body.shape.axis = a == "x" ? 0 : a == "y" ? 1 : 2;
    }
    mass = &f[3];
    at = &f[4];
    quat = &f[5];
  } else {
    return error(line, subject + ": shape = " + shown(shape) + " is not a shape: must be sphere, box or capsule");
  }

  // mass, placement and orientation
  body.mass = mass->numbers[0];
  EVO_RETURN_IF_ERROR(check_in(line, subject, "mass", body.mass, kMinBodyMass, false, kMaxBodyMass, "kg"));
  EVO_RETURN_IF_ERROR(position(line, subject, "at", at->numbers, body.position));
  if (quat->present) {
    const std::vector<double>& q = quat->numbers;
    const double m = std::max({std::fabs(q[0]), std::fabs(q[1]), std::fabs(q[2]), std::fabs(q[3])});
    double s = 0.0;
    if (m > 0.0) {
      const double w = q[0] / m, x = q[1] / m, y = q[2] / m, z = q[3] / m;
      s = std::sqrt(w * w + x * x + y * y + z * z);
      body.orientation = {w / s, x / s, y / s, z / s};
    }
    if (!(m * s >= kMinVectorNorm)) {
      return error(line, subject + ": quat = (" + num(q[0]) + ", " + num(q[1]) + ", " + num(q[2]) + ", " + num(q[3]) +
                             ") is zero: its length must be at least " + num(kMinVectorNorm));
    }
  }

  // nothing starts inside the ground
  const double low = lowest_point(body);
  if (low < -kGroundTolerance) {
    return error(line, subject + ": lowest point z = " + num(low) + " is below the ground plane z = 0 (tolerance " +
                           num(kGroundTolerance) + " m)");
  }
  model_.bodies.push_back(std::move(body));
  return Status::ok();
}

Status Parser::joint_statement(int line, std::span<const std::string_view> t) {
  if (t.size() < 2) return error(line, "joint: missing the joint's name");
  const std::string name(t[1]);
  const std::string subject = "joint " + shown(name);
  if (!is_name(name)) {
    return error(line, subject + ": name must be 1 to " + std::to_string(kMaxNameLength) +
                           " letters, digits or '_', not starting with a digit");
  }
  if (const int other = model_.find_joint(name); other >= 0) {
    return error(line,
                 subject + ": name is already used by the joint on line " + std::to_string(model_.joints[other].line));
  }
  if (static_cast<int>(model_.joints.size()) >= kMaxJoints) {
    return error(line, subject + ": too many joints: at most " + std::to_string(kMaxJoints));
  }
  if (t.size() < 3) return error(line, subject + ": missing the type: hinge, universal or fixed");

  // the type fixes the fields
  Joint joint;
  joint.name = name;
  joint.line = line;
  std::span<const FieldSpec> specs;
  const std::string_view type = t[2];
  if (type == "hinge") {
    joint.type = JointType::kHinge;
    specs = kHingeFields;
  } else if (type == "universal") {
    joint.type = JointType::kUniversal;
    specs = kUniversalFields;
  } else if (type == "fixed") {
    joint.type = JointType::kFixed;
  } else {
    return error(line, subject + ": type = " + shown(type) + " is not a joint type: must be hinge, universal or fixed");
  }

  // parent and child bodies, resolved by name in finish()
  static constexpr const char* kRole[] = {"parent", "child"};
  std::array<Reference, 2> bodies;
  for (int k = 0; k < 2; ++k) {
    const std::size_t pos = 3 + static_cast<std::size_t>(k);
    if (pos >= t.size() || find_spec(specs, t[pos]) >= 0) {
      return error(line, subject + ": missing the " + kRole[k] + " body (joint NAME TYPE PARENT CHILD ...)");
    }
    if (!is_name(t[pos])) {
      return error(line, subject + ": " + kRole[k] + " = " + shown(t[pos]) + " is not a body name");
    }
    bodies[k] = {std::string(t[pos]), line};
  }
  if (bodies[0].name == bodies[1].name) {
    return error(line, subject + ": connects body " + bodies[0].name + " to itself: parent and child must differ");
  }
  std::vector<FieldValue> f;
  EVO_RETURN_IF_ERROR(read_fields(line, subject, t, 5, "the child body", specs, f));

  // one motorised DOF per axis
  if (joint.type != JointType::kFixed) {
    EVO_RETURN_IF_ERROR(position(line, subject, "anchor", f[0].numbers, joint.anchor));
    const bool hinge = joint.type == JointType::kHinge;
    const int n = hinge ? 1 : 2;
    joint.dofs.resize(n);
    for (int k = 0; k < n; ++k) {
      JointDof& d = joint.dofs[k];
      const std::string suffix = hinge ? "" : std::to_string(k + 1);
      EVO_RETURN_IF_ERROR(unit_vector(line, subject, hinge ? std::string("axis") : "axes (axis " + suffix + ")",
                                      f[1].numbers, 3 * static_cast<std::size_t>(k), d.axis));
      d.lo = f[2].numbers[2 * k];
      d.hi = f[2].numbers[2 * k + 1];
      const std::string lo = "limits lo" + suffix, hi = "limits hi" + suffix;
      EVO_RETURN_IF_ERROR(check_in(line, subject, lo, d.lo, -kMaxJointAngle, false, kMaxJointAngle, "rad"));
      EVO_RETURN_IF_ERROR(check_in(line, subject, hi, d.hi, -kMaxJointAngle, false, kMaxJointAngle, "rad"));
      if (d.lo > d.hi) {
        return error(line, subject + ": " + lo + " = " + num(d.lo) + " is above hi" + suffix + " = " + num(d.hi));
      }
      if (d.lo == d.hi) {
        return error(line,
                     subject + ": " + lo + " = " + num(d.lo) + " equals hi" + suffix + ": the joint could not move");
      }
      if (d.lo > 0.0 || d.hi < 0.0) {
        return error(line, subject + ": " + lo + " = " + num(d.lo) + ", hi" + suffix + " = " + num(d.hi) +
                               " exclude the initial pose (angle 0)");
      }
      d.max_torque = f[3].numbers[k];
      EVO_RETURN_IF_ERROR(check_in(line, subject, "torque" + suffix, d.max_torque, 0.0, true, kMaxMotorTorque, "N m"));
      if (f[4].present) {
        d.max_speed = f[4].numbers[k];
        EVO_RETURN_IF_ERROR(check_in(line, subject, "speed" + suffix, d.max_speed, 0.0, true, kMaxMotorSpeed, "rad/s"));
      }
    }
    if (!hinge) {
      const Vec3 &a = joint.dofs[0].axis, &b = joint.dofs[1].axis;
      const double cos = a.x * b.x + a.y * b.y + a.z * b.z;
      if (std::fabs(cos) > kPerpendicularTolerance) {
        return error(line, subject + ": axes " + vec_text(a) + " and " + vec_text(b) +
                               " are not perpendicular: |cos| = " + num(std::fabs(cos)) + " is above " +
                               num(kPerpendicularTolerance));
      }
    }
  }
  joint.first_dof = dof_;
  dof_ += static_cast<int>(joint.dofs.size());
  model_.joints.push_back(std::move(joint));
  joint_bodies_.push_back(std::move(bodies));
  return Status::ok();
}

Status Parser::torso_statement(int line, std::span<const std::string_view> t) {
  if (torso_.line != 0) return error(line, "torso: given twice (first on line " + std::to_string(torso_.line) + ")");
  if (t.size() < 2) return error(line, "torso: missing the torso body's name");
  if (t.size() > 2) return error(line, "torso: extra value '" + shown(t[2]) + "' after the name");
  torso_ = {std::string(t[1]), line};
  return Status::ok();
}

Status Parser::foot_statement(int line, std::span<const std::string_view> t) {
  if (t.size() < 2) return error(line, "foot: missing the foot bodies' names");
  for (std::size_t k = 1; k < t.size(); ++k) {
    for (const Reference& other : feet_) {
      if (other.name == t[k]) {
        return error(line, "foot: foot = " + shown(other.name) + " is listed twice (also on line " +
                               std::to_string(other.line) + ")");
      }
    }
    feet_.push_back({std::string(t[k]), line});
  }
  return Status::ok();
}

Expected<RobotModel> Parser::finish(int last_line) {
  const int eof = std::max(last_line, 1);
  if (robot_line_ == 0) return error(eof, "end of file: no robot statement (robot NAME)");
  if (model_.bodies.empty()) return error(eof, "end of file: no body statement: a robot needs at least 1 body");

  // the torso: named, or the first body
  if (torso_.line != 0) {
    model_.torso = model_.find_body(torso_.name);
    if (model_.torso < 0) return error(torso_.line, "torso: torso = " + shown(torso_.name) + " is not a known body");
  }

  // the feet
  for (const Reference& f : feet_) {
    const int b = model_.find_body(f.name);
    if (b < 0) return error(f.line, "foot: foot = " + shown(f.name) + " is not a known body");
    model_.feet.push_back(b);
  }

  // joint bodies, and the joints form a tree: no loop closes, every body is reached
  std::vector<int> set(model_.bodies.size());
  std::iota(set.begin(), set.end(), 0);
  static constexpr const char* kRole[] = {"parent", "child"};
  for (std::size_t j = 0; j < model_.joints.size(); ++j) {
    Joint& joint = model_.joints[j];
    int ends[2];
    for (int k = 0; k < 2; ++k) {
      const Reference& r = joint_bodies_[j][k];
      ends[k] = model_.find_body(r.name);
      if (ends[k] < 0) {
        return error(joint.line,
                     "joint " + joint.name + ": " + kRole[k] + " = " + shown(r.name) + " is not a known body");
      }
    }
    joint.parent = ends[0];
    joint.child = ends[1];
    const int a = find_root(set, ends[0]), b = find_root(set, ends[1]);
    if (a == b) {
      return error(joint.line, "joint " + joint.name + ": closes a loop: " + joint_bodies_[j][0].name + " and " +
                                   joint_bodies_[j][1].name + " are already connected (joints must form a tree)");
    }
    set[a] = b;
  }
  const int root = find_root(set, model_.torso);
  for (std::size_t b = 0; b < model_.bodies.size(); ++b) {
    if (find_root(set, static_cast<int>(b)) != root) {
      const Body& body = model_.bodies[b];
      return error(body.line,
                   "body " + body.name + ": not connected by joints to the torso " + model_.bodies[model_.torso].name);
    }
  }
  if (dof_ == 0) {
    return error(eof, "end of file: no degree of freedom: a robot needs at least 1 hinge or universal joint");
  }
  return std::move(model_);
}

}  // namespace

Expected<RobotModel> parse_robot(std::string_view text, std::string_view source_name) {
  Parser parser(source_name);
  if (text.size() > kMaxRobotFileBytes) {
    return invalid_argument(std::string(source_name) + ": is " + std::to_string(text.size()) + " bytes long: at most " +
                            std::to_string(kMaxRobotFileBytes));
  }

  // one statement per line; '#' starts a comment
  int line = 0;
  std::size_t start = 0;
  std::vector<std::string_view> tokens;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view s = text.substr(start, end - start);
    start = end + 1;
    ++line;
    if (s.size() > static_cast<std::size_t>(kMaxLineLength)) {
      return parser.error(
          line, "line is " + std::to_string(s.size()) + " characters long: at most " + std::to_string(kMaxLineLength));
    }
    if (const std::size_t hash = s.find('#'); hash != std::string_view::npos) s = s.substr(0, hash);
    tokens.clear();
    std::size_t i = 0;
    while (i < s.size()) {
      while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
      std::size_t j = i;
      while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
      if (j > i) tokens.push_back(s.substr(i, j - i));
      i = j;
    }
    if (!tokens.empty()) EVO_RETURN_IF_ERROR(parser.statement(line, tokens));
  }
  return parser.finish(line);
}

Expected<RobotModel> load_robot(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(StatusCode::kNotFound, "cannot open " + path + ": " + std::strerror(errno));
  // read at most one byte past the limit, so that an oversized file is refused without reading it all
  std::string text(kMaxRobotFileBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) return Status(StatusCode::kUnavailable, "cannot read " + path + ": " + std::strerror(errno));
  text.resize(static_cast<std::size_t>(in.gcount()));
  return parse_robot(text, path);
}

}  // namespace evo
