#include "evo/robot.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#ifndef EVO_ROBOTS_DIR
#error "EVO_ROBOTS_DIR must name the folder of the shipped .robot files"
#endif

namespace evo {
namespace {

const std::string kRobotsDir = EVO_ROBOTS_DIR;

Expected<RobotModel> load_shipped(const std::string& file) { return load_robot(kRobotsDir + "/" + file); }

const Body& body(const RobotModel& m, const char* name) {
  const int i = m.find_body(name);
  EXPECT_GE(i, 0) << name;
  return m.bodies.at(std::max(i, 0));
}

TEST(Robot, PathsContainASlashOrEndInDotRobot) {
  EXPECT_TRUE(is_robot_path("./humanoid"));
  EXPECT_TRUE(is_robot_path("/abs/path"));
  EXPECT_TRUE(is_robot_path("crab.robot"));
  EXPECT_FALSE(is_robot_path("humanoid"));
  EXPECT_FALSE(is_robot_path("quadruped"));
  EXPECT_FALSE(is_robot_path(""));
  EXPECT_FALSE(is_robot_path("robot"));
}

TEST(Robot, ShippedHumanoidHasThePapersStructure) {
  const auto m = load_shipped("humanoid.robot");
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->name, "humanoid");
  EXPECT_EQ(m->bodies.size(), 12u);
  EXPECT_EQ(m->joints.size(), 11u);
  EXPECT_EQ(m->dof(), 15);
  EXPECT_EQ(m->actuator_count(), 15);
  EXPECT_EQ(m->bodies[m->torso].name, "torso");
  ASSERT_EQ(m->feet.size(), 2u);
  EXPECT_EQ(m->bodies[m->feet[0]].name, "foot_l");
  EXPECT_EQ(m->bodies[m->feet[1]].name, "foot_r");
  // 15 angles + 15 rates + gravity 3 + gyro 3 + height 1 + 2 contacts
  EXPECT_EQ(m->sensor_count(), 39);
  EXPECT_GE(m->total_mass(), 60.0);
  EXPECT_LE(m->total_mass(), 80.0);

  // the DOFs: neck 1, shoulders 2 + 2, elbows 1 + 1, hips 2 + 2, knees 1 + 1, ankles 1 + 1, numbered in file order
  int next = 0;
  for (const Joint& j : m->joints) {
    EXPECT_EQ(j.first_dof, next) << j.name;
    next += static_cast<int>(j.dofs.size());
    const bool two = j.name.starts_with("shoulder") || j.name.starts_with("hip");
    EXPECT_EQ(j.type, two ? JointType::kUniversal : JointType::kHinge) << j.name;
    for (const JointDof& d : j.dofs) {
      EXPECT_LE(d.lo, 0.0) << j.name;
      EXPECT_GE(d.hi, 0.0) << j.name;
      EXPECT_GT(d.max_torque, 0.0) << j.name;
    }
  }
}

TEST(Robot, ShippedHumanoidHasTable2Dimensions) {
  const auto m = load_shipped("humanoid.robot");
  ASSERT_TRUE(m) << m.status().message();
  const Body& head = body(*m, "head");
  EXPECT_EQ(head.shape.kind, ShapeKind::kSphere);
  EXPECT_DOUBLE_EQ(head.shape.radius, 0.188);
  // Table 2 lists width x depth x height; box edges are along x (depth), y (width), z (height)
  const Body& torso = body(*m, "torso");
  EXPECT_EQ(torso.shape.kind, ShapeKind::kBox);
  EXPECT_DOUBLE_EQ(torso.shape.size.y, 0.9);
  EXPECT_DOUBLE_EQ(torso.shape.size.x, 0.25);
  EXPECT_DOUBLE_EQ(torso.shape.size.z, 1.0);
  for (const char* name : {"foot_l", "foot_r"}) {
    const Body& foot = body(*m, name);
    EXPECT_EQ(foot.shape.kind, ShapeKind::kBox);
    EXPECT_DOUBLE_EQ(foot.shape.size.y, 0.4) << name;
    EXPECT_DOUBLE_EQ(foot.shape.size.x, 0.5) << name;
    EXPECT_DOUBLE_EQ(foot.shape.size.z, 0.1) << name;
  }
  // capped cylinders: diameter and length from Table 2, vertical
  for (const char* name : {"uarm_l", "uarm_r", "larm_l", "larm_r"}) {
    const Body& arm = body(*m, name);
    EXPECT_EQ(arm.shape.kind, ShapeKind::kCapsule);
    EXPECT_DOUBLE_EQ(2 * arm.shape.radius, 0.14) << name;
    EXPECT_DOUBLE_EQ(arm.shape.length, 0.44) << name;
    EXPECT_EQ(arm.shape.axis, 2) << name;
  }
  for (const char* name : {"thigh_l", "thigh_r", "shank_l", "shank_r"}) {
    const Body& leg = body(*m, name);
    EXPECT_EQ(leg.shape.kind, ShapeKind::kCapsule);
    EXPECT_DOUBLE_EQ(2 * leg.shape.radius, 0.20) << name;
    EXPECT_DOUBLE_EQ(leg.shape.length, 0.7) << name;
  }
}

TEST(Robot, ShippedHumanoidStandsOnItsFeet) {
  const auto m = load_shipped("humanoid.robot");
  ASSERT_TRUE(m) << m.status().message();
  // feet flat on the ground; every other body clear of it
  for (int i = 0; i < static_cast<int>(m->bodies.size()); ++i) {
    const Body& b = m->bodies[i];
    const bool foot = std::find(m->feet.begin(), m->feet.end(), i) != m->feet.end();
    if (foot) {
      EXPECT_NEAR(lowest_point(b), 0.0, 1e-9) << b.name;
    } else {
      EXPECT_GT(lowest_point(b), 0.05) << b.name;
    }
  }
  // the centre of mass is above the feet's footprint
  double x_lo = 1e9, x_hi = -1e9, y_lo = 1e9, y_hi = -1e9;
  for (const int f : m->feet) {
    const Body& b = m->bodies[f];
    x_lo = std::min(x_lo, b.position.x - b.shape.size.x / 2);
    x_hi = std::max(x_hi, b.position.x + b.shape.size.x / 2);
    y_lo = std::min(y_lo, b.position.y - b.shape.size.y / 2);
    y_hi = std::max(y_hi, b.position.y + b.shape.size.y / 2);
  }
  const Vec3 com = m->center_of_mass();
  EXPECT_GT(com.x, x_lo);
  EXPECT_LT(com.x, x_hi);
  EXPECT_GT(com.y, y_lo);
  EXPECT_LT(com.y, y_hi);
  EXPECT_NEAR(com.y, 0.0, 1e-12);  // left-right symmetric
  // joints sit where the two bodies meet: the knee anchor is the thigh's lower and the shank's upper cap centre
  const Joint& knee = m->joints[m->find_joint("knee_l")];
  const Body& thigh = m->bodies[knee.parent];
  const Body& shank = m->bodies[knee.child];
  EXPECT_EQ(thigh.name, "thigh_l");
  EXPECT_EQ(shank.name, "shank_l");
  EXPECT_NEAR(knee.anchor.z, thigh.position.z - thigh.shape.length / 2, 1e-12);
  EXPECT_NEAR(knee.anchor.z, shank.position.z + shank.shape.length / 2, 1e-12);
}

TEST(Robot, ShippedQuadrupedParses) {
  const auto m = load_shipped("quadruped.robot");
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->name, "quadruped");
  EXPECT_EQ(m->bodies.size(), 9u);
  EXPECT_EQ(m->joints.size(), 8u);
  EXPECT_EQ(m->dof(), 8);
  EXPECT_EQ(m->torso, 0);  // no torso statement: the first body
  EXPECT_EQ(m->feet.size(), 4u);
  EXPECT_EQ(m->sensor_count(), 2 * 8 + 7 + 4);
  EXPECT_DOUBLE_EQ(m->joints[0].dofs[0].max_speed, 8.0);
  for (const int f : m->feet) EXPECT_NEAR(lowest_point(m->bodies[f]), 0.0, 1e-9) << m->bodies[f].name;
}

TEST(Robot, SensorLayoutIsContiguous) {
  const auto m = load_shipped("humanoid.robot");
  ASSERT_TRUE(m) << m.status().message();
  const SensorLayout s = m->sensor_layout();
  EXPECT_EQ(s.angles, 0);
  EXPECT_EQ(s.rates, 15);
  EXPECT_EQ(s.gravity, 30);
  EXPECT_EQ(s.gyro, 33);
  EXPECT_EQ(s.height, 36);
  EXPECT_EQ(s.contacts, 37);
  EXPECT_EQ(s.count, 39);
}

// a small valid robot; error cases replace or append one line
const std::vector<std::string> kBase = {
    "robot t",                                                                              // 1
    "body a box 0.2 0.2 0.2 mass 1 at 0 0 0.1",                                             // 2
    "body b sphere 0.1 mass 1 at 0 0 0.5   # a comment",                                    // 3
    "joint j hinge a b anchor 0 0 0.3 axis 0 1 0 limits -1 1 torque 10",                    // 4
    "body c capsule radius 0.05 length 0.2 mass 1 at 0 0.5 0.5",                            // 5
    "joint u universal a c anchor 0 0.2 0.3 axes 0 1 0 1 0 0 limits -1 1 -1 1 torque 5 5",  // 6
    "foot a",                                                                               // 7
};

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += l + "\n";
  return s;
}

// the base with line `n` (1-based) replaced; n past the end appends
std::string with_line(int n, const std::string& text) {
  std::vector<std::string> lines = kBase;
  if (n > static_cast<int>(lines.size())) {
    lines.push_back(text);
  } else {
    lines[n - 1] = text;
  }
  return join(lines);
}

// a file that is not robot text (a robot path may name any file) is refused without its contents
// in the message, and so are control characters
TEST(Robot, ErrorsShowNoTokenThatIsNotAWordOrNumber) {
  const auto passwd = parse_robot("root:x:0:0:root:/root:/bin/bash\n", "walk.robot_file");
  ASSERT_FALSE(passwd);
  EXPECT_EQ(passwd.status().message(),
            "walk.robot_file:1: unknown statement '[31 bytes, not shown]': expected robot, body, joint, torso or foot");
  const auto escape = parse_robot(with_line(3, "body b\x1b[2J sphere 0.1 mass 1 at 0 0 0.5"), "t.robot");
  ASSERT_FALSE(escape);
  EXPECT_EQ(escape.status().message().find('\x1b'), std::string::npos) << escape.status().message();
  EXPECT_NE(escape.status().message().find("t.robot:3: body [5 bytes, not shown]: name must be"), std::string::npos)
      << escape.status().message();
  // words and numbers are still quoted
  const auto mas = parse_robot(with_line(3, "body b sphere 0.1 mas 1 at 0 0 0.5"), "t.robot");
  ASSERT_FALSE(mas);
  EXPECT_NE(mas.status().message().find("unknown field 'mas'"), std::string::npos) << mas.status().message();
}

TEST(Robot, BaseRobotParses) {
  const auto m = parse_robot(join(kBase), "t.robot");
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->bodies.size(), 3u);
  EXPECT_EQ(m->dof(), 3);
  EXPECT_EQ(m->joints[1].first_dof, 1);
  EXPECT_EQ(m->joints[0].parent, 0);
  EXPECT_EQ(m->joints[0].child, 1);
  EXPECT_EQ(m->joints[1].child, 2);
  EXPECT_DOUBLE_EQ(m->joints[0].dofs[0].max_speed, kDefaultMotorSpeed);
  EXPECT_EQ(m->bodies[2].shape.axis, 2);  // capsules default to the body z axis
  EXPECT_EQ(m->torso, 0);
}

TEST(Robot, NormalisesAxesAndQuaternions) {
  const auto m = parse_robot(with_line(4, "joint j hinge a b anchor 0 0 0.3 axis 0 3 4 limits -1 1 torque 10") +
                                 "body d box 0.1 0.2 0.4 mass 1 at 1 0 0.1 quat 2 2 0 0\n"
                                 "joint k fixed a d\n",
                             "t.robot");
  ASSERT_TRUE(m) << m.status().message();
  const Vec3 axis = m->joints[0].dofs[0].axis;
  EXPECT_DOUBLE_EQ(axis.y, 0.6);
  EXPECT_DOUBLE_EQ(axis.z, 0.8);
  const Quat q = m->bodies[3].orientation;
  EXPECT_DOUBLE_EQ(q.w, std::sqrt(0.5));
  EXPECT_DOUBLE_EQ(q.x, std::sqrt(0.5));
  // turned 90 degrees about x, the box's 0.2 y edge is vertical: it reaches z = 0.1 - 0.1 = 0
  EXPECT_NEAR(lowest_point(m->bodies[3]), 0.0, 1e-12);
  EXPECT_TRUE(m->joints[2].dofs.empty());
  EXPECT_EQ(m->dof(), 3);
  // the same box upright would reach z = 0.1 - 0.2, into the ground
  const auto sunk = parse_robot(join(kBase) + "body d box 0.1 0.2 0.4 mass 1 at 1 0 0.1\n", "t.robot");
  ASSERT_FALSE(sunk);
  EXPECT_NE(sunk.status().message().find("t.robot:8: body d: lowest point z = -0.1"), std::string::npos)
      << sunk.status().message();
}

TEST(Robot, CommentsBlankLinesTabsAndCrlfAreIgnored) {
  std::string text = "# header\n\n";
  for (const std::string& l : kBase) text += "\t" + l + "   \r\n";
  const auto m = parse_robot(text, "t.robot");
  ASSERT_TRUE(m) << m.status().message();
  EXPECT_EQ(m->joints.size(), 2u);
}

// one error case: the robot text, the line and words its message must contain
struct ErrorCase {
  const char* what;
  std::string text;
  int line;
  std::vector<std::string> words;
};

std::vector<ErrorCase> error_cases() {
  const std::string hinge = "joint j hinge a b anchor 0 0 0.3 ";
  return {
      {"unknown statement", with_line(8, "bdy d sphere 1 mass 1 at 0 0 1"), 8, {"unknown statement 'bdy'"}},
      {"unknown field", with_line(3, "body b sphere 0.1 masss 1 at 0 0 0.5"), 3, {"body b", "unknown field 'masss'"}},
      {"unknown shape", with_line(3, "body b cone 0.1 mass 1 at 0 0 0.5"), 3, {"body b", "shape = cone"}},
      {"unknown joint type", with_line(4, "joint j ball a b anchor 0 0 0.3"), 4, {"joint j", "type = ball"}},
      {"missing value", with_line(3, "body b sphere 0.1 mass 1 at 0 0"), 3, {"body b", "at needs 3 values", "found 2"}},
      {"missing value before next field",
       with_line(4, hinge + "axis 0 1 limits -1 1 torque 10"),
       4,
       {"joint j", "axis needs 3 values", "found 2"}},
      {"missing sphere radius", with_line(3, "body b sphere mass 1 at 0 0 0.5"), 3, {"body b", "sphere needs 1 value"}},
      {"missing required field", with_line(3, "body b sphere 0.1 at 0 0 0.5"), 3, {"body b", "missing field mass"}},
      {"missing torque", with_line(4, hinge + "axis 0 1 0 limits -1 1"), 4, {"joint j", "missing field torque"}},
      {"missing universal torque",
       with_line(6, "joint u universal a c anchor 0 0.2 0.3 axes 0 1 0 1 0 0 limits -1 1 -1 1 torque 5"),
       6,
       {"joint u", "torque needs 2 values", "found 1"}},
      {"extra value",
       with_line(3, "body b sphere 0.1 mass 1 2 at 0 0 0.5"),
       3,
       {"body b", "extra value '2' after mass"}},
      {"extra size", with_line(3, "body b sphere 0.1 0.2 mass 1 at 0 0 0.5"), 3, {"body b", "extra value '0.2'"}},
      {"extra robot name", with_line(1, "robot t u"), 1, {"robot", "extra value 'u'"}},
      {"field twice", with_line(3, "body b sphere 0.1 mass 1 mass 2 at 0 0 0.5"), 3, {"body b", "mass is given twice"}},
      {"non-number",
       with_line(3, "body b sphere 0.1 mass heavy at 0 0 0.5"),
       3,
       {"body b", "mass: 'heavy' is not a number"}},
      {"half a number", with_line(3, "body b sphere 0.1 mass 1.5kg at 0 0 0.5"), 3, {"mass: '1.5kg' is not a number"}},
      {"nan", with_line(3, "body b sphere 0.1 mass nan at 0 0 0.5"), 3, {"body b", "mass = nan is not finite"}},
      {"inf", with_line(3, "body b sphere 0.1 mass 1 at 0 inf 0.5"), 3, {"body b", "at = inf is not finite"}},
      {"overflow", with_line(3, "body b sphere 0.1 mass 1 at 0 1e999 0.5"), 3, {"at = 1e999", "outside the range"}},
      {"negative mass",
       with_line(3, "body b sphere 0.1 mass -5 at 0 0 0.5"),
       3,
       {"body b", "mass = -5 is out of range", "[0.001, 1000] kg"}},
      // ODE asserts (and aborts the process) on bodies this light or small once they move
      {"tiny mass",
       with_line(3, "body b sphere 0.1 mass 1e-20 at 0 0 0.5"),
       3,
       {"body b", "mass = 1e-20 is out of range", "[0.001, 1000] kg"}},
      {"tiny radius",
       with_line(3, "body b sphere 1e-10 mass 1 at 0 0 0.5"),
       3,
       {"body b", "radius = 1e-10 is out of range", "[0.001, 10] m"}},
      {"tiny box size",
       with_line(2, "body a box 0.2 0.2 0.0005 mass 1 at 0 0 0.1"),
       2,
       {"body a", "size z = 0.0005 is out of range", "[0.001, 10] m"}},
      {"tiny capsule radius",
       with_line(5, "body c capsule radius 1e-4 length 0.2 mass 1 at 0 0.5 0.5"),
       5,
       {"body c", "radius = 0.0001 is out of range", "[0.001, 10] m"}},
      {"zero mass", with_line(3, "body b sphere 0.1 mass 0 at 0 0 0.5"), 3, {"mass = 0 is out of range"}},
      {"heavy mass", with_line(3, "body b sphere 0.1 mass 2000 at 0 0 0.5"), 3, {"mass = 2000 is out of range"}},
      {"negative radius",
       with_line(3, "body b sphere -0.1 mass 1 at 0 0 0.5"),
       3,
       {"body b", "radius = -0.1 is out of range"}},
      {"negative box size",
       with_line(2, "body a box 0.2 -0.2 0.2 mass 1 at 0 0 0.1"),
       2,
       {"body a", "size y = -0.2 is out of range"}},
      {"zero capsule length",
       with_line(5, "body c capsule radius 0.05 length 0 mass 1 at 0 0.5 0.5"),
       5,
       {"body c", "length = 0 is out of range"}},
      {"bad capsule axis",
       with_line(5, "body c capsule radius 0.05 length 0.2 axis w mass 1 at 0 0.5 0.5"),
       5,
       {"body c", "axis = w"}},
      {"far position",
       with_line(3, "body b sphere 0.1 mass 1 at 0 0 500"),
       3,
       {"at z = 500 is out of range", "[-100, 100] m"}},
      {"zero quat", with_line(3, "body b sphere 0.1 mass 1 at 0 0 0.5 quat 0 0 0 0"), 3, {"body b", "quat", "is zero"}},
      {"below ground", with_line(3, "body b sphere 0.1 mass 1 at 0 0 0.05"), 3, {"body b", "lowest point z = -0.05"}},
      {"bad name", with_line(3, "body 3b sphere 0.1 mass 1 at 0 0 0.5"), 3, {"body 3b", "name must be"}},
      {"duplicate body",
       with_line(5, "body b sphere 0.1 mass 1 at 0 0 0.5"),
       5,
       {"body b", "already used by the body on line 3"}},
      {"duplicate joint",
       with_line(6, "joint j universal a c anchor 0 0.2 0.3 axes 0 1 0 1 0 0 limits -1 1 -1 1 torque 5 5"),
       6,
       {"joint j", "already used by the joint on line 4"}},
      {"unknown parent",
       with_line(4, "joint j hinge x b anchor 0 0 0.3 axis 0 1 0 limits -1 1 torque 10"),
       4,
       {"joint j", "parent = x is not a known body"}},
      {"unknown child",
       with_line(4, hinge.substr(0, 16) + "z anchor 0 0 0.3 axis 0 1 0 limits -1 1 torque 10"),
       4,
       {"joint j", "child = z is not a known body"}},
      {"missing child",
       with_line(4, "joint j hinge a anchor 0 0 0.3 axis 0 1 0 limits -1 1 torque 10"),
       4,
       {"joint j", "missing the child body"}},
      {"joint to itself",
       with_line(4, "joint j hinge b b anchor 0 0 0.3 axis 0 1 0 limits -1 1 torque 10"),
       4,
       {"joint j", "connects body b to itself"}},
      {"limits lo above hi",
       with_line(4, hinge + "axis 0 1 0 limits 0.5 -0.1 torque 10"),
       4,
       {"joint j: limits lo = 0.5 is above hi = -0.1"}},
      {"limits lo equals hi",
       with_line(4, hinge + "axis 0 1 0 limits 0 0 torque 10"),
       4,
       {"joint j", "limits lo = 0 equals hi"}},
      {"universal limits lo2 above hi2",
       with_line(6, "joint u universal a c anchor 0 0.2 0.3 axes 0 1 0 1 0 0 limits -1 1 1 -1 torque 5 5"),
       6,
       {"joint u: limits lo2 = 1 is above hi2 = -1"}},
      {"limits exclude initial pose",
       with_line(4, hinge + "axis 0 1 0 limits 0.1 0.5 torque 10"),
       4,
       {"joint j", "limits lo = 0.1", "initial pose"}},
      {"limit beyond pi",
       with_line(4, hinge + "axis 0 1 0 limits -4 1 torque 10"),
       4,
       {"joint j", "limits lo = -4 is out of range"}},
      {"zero axis",
       with_line(4, hinge + "axis 0 0 0 limits -1 1 torque 10"),
       4,
       {"joint j", "axis = (0, 0, 0) is zero"}},
      {"zero universal axis",
       with_line(6, "joint u universal a c anchor 0 0.2 0.3 axes 0 1 0 0 0 0 limits -1 1 -1 1 torque 5 5"),
       6,
       {"joint u", "axes (axis 2) = (0, 0, 0) is zero"}},
      {"parallel universal axes",
       with_line(6, "joint u universal a c anchor 0 0.2 0.3 axes 0 1 0 0 2 0 limits -1 1 -1 1 torque 5 5"),
       6,
       {"joint u", "not perpendicular"}},
      {"zero torque",
       with_line(4, hinge + "axis 0 1 0 limits -1 1 torque 0"),
       4,
       {"joint j", "torque = 0 is out of range", "N m"}},
      {"negative torque",
       with_line(4, hinge + "axis 0 1 0 limits -1 1 torque -3"),
       4,
       {"joint j", "torque = -3 is out of range"}},
      {"negative universal torque",
       with_line(6, "joint u universal a c anchor 0 0.2 0.3 axes 0 1 0 1 0 0 limits -1 1 -1 1 torque 5 -5"),
       6,
       {"joint u", "torque2 = -5 is out of range"}},
      {"zero speed",
       with_line(4, hinge + "axis 0 1 0 limits -1 1 torque 10 speed 0"),
       4,
       {"joint j", "speed = 0 is out of range", "rad/s"}},
      {"fixed joint with fields",
       with_line(4, "joint j fixed a b anchor 0 0 0.3"),
       4,
       {"joint j", "unknown field 'anchor'"}},
      {"loop",
       with_line(8, "joint k hinge b c anchor 0 0 0.3 axis 0 1 0 limits -1 1 torque 10"),
       8,
       {"joint k", "closes a loop"}},
      {"disconnected body", with_line(8, "body d sphere 0.1 mass 1 at 2 0 0.5"), 8, {"body d", "not connected"}},
      {"unknown foot", with_line(7, "foot a q"), 7, {"foot = q is not a known body"}},
      {"foot twice", with_line(8, "foot a"), 8, {"foot = a is listed twice", "line 7"}},
      {"unknown torso", with_line(8, "torso q"), 8, {"torso = q is not a known body"}},
      {"torso twice", with_line(8, "torso a") + "torso b\n", 9, {"torso", "given twice"}},
      {"robot twice", with_line(8, "robot u"), 8, {"robot", "given twice"}},
      {"no robot statement", with_line(1, "# no name"), 7, {"end of file", "no robot statement"}},
      {"no bodies", "robot t\n# nothing else\n", 2, {"end of file", "no body statement"}},
      {"no degree of freedom", "robot t\nbody a sphere 0.1 mass 1 at 0 0 0.1\n", 2, {"no degree of freedom"}},
      {"line too long",
       with_line(8, "# " + std::string(2000, 'x')),
       8,
       {"line is 2002 characters long", "at most 1024"}},
  };
}

TEST(Robot, EveryErrorNamesSourceLineAndField) {
  for (const ErrorCase& c : error_cases()) {
    const auto m = parse_robot(c.text, "t.robot");
    ASSERT_FALSE(m) << c.what << ": parsed";
    const std::string& msg = m.status().message();
    EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument) << c.what;
    const std::string prefix = "t.robot:" + std::to_string(c.line) + ": ";
    EXPECT_EQ(msg.rfind(prefix, 0), 0u) << c.what << ": " << msg;
    for (const std::string& w : c.words) EXPECT_NE(msg.find(w), std::string::npos) << c.what << ": " << msg;
  }
}

TEST(Robot, BodyAndJointCountsAreLimited) {
  // a chain of kMaxBodies + 1 spheres: the body past the limit is refused on its own line
  std::string text = "robot chain\n";
  for (int i = 0; i <= kMaxBodies; ++i) {
    text += "body b" + std::to_string(i) + " sphere 0.1 mass 1 at 0 0 " + std::to_string(1 + i) + "\n";
  }
  const auto m = parse_robot(text, "chain.robot");
  ASSERT_FALSE(m);
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.status().message().rfind(
                "chain.robot:" + std::to_string(kMaxBodies + 2) + ": body b64: too many bodies: at most 64", 0),
            0u)
      << m.status().message();

  // kMaxBodies bodies and kMaxBodies - 1 joints is the largest tree
  text = "robot chain\n";
  for (int i = 0; i < kMaxBodies; ++i) {
    text += "body b" + std::to_string(i) + " sphere 0.1 mass 1 at 0 0 " + std::to_string(1 + i) + "\n";
  }
  for (int i = 1; i < kMaxBodies; ++i) {
    text += "joint j" + std::to_string(i) + " hinge b" + std::to_string(i - 1) + " b" + std::to_string(i) +
            " anchor 0 0 " + std::to_string(i) + ".5 axis 1 0 0 limits -1 1 torque 1\n";
  }
  const auto ok = parse_robot(text, "chain.robot");
  ASSERT_TRUE(ok) << ok.status().message();
  EXPECT_EQ(ok->dof(), kMaxBodies - 1);
}

TEST(Robot, JointCountIsLimited) {
  // kMaxJoints + 1 joints among two bodies: the joint past the limit is refused on its own line
  std::string text = "robot many\nbody a sphere 0.1 mass 1 at 0 0 1\nbody b sphere 0.1 mass 1 at 0 0 2\n";
  for (int i = 0; i <= kMaxJoints; ++i) {
    text += "joint j" + std::to_string(i) + " hinge a b anchor 0 0 1.5 axis 1 0 0 limits -1 1 torque 1\n";
  }
  const auto m = parse_robot(text, "many.robot");
  ASSERT_FALSE(m);
  EXPECT_EQ(m.status().message().rfind(
                "many.robot:" + std::to_string(kMaxJoints + 4) + ": joint j64: too many joints: at most 64", 0),
            0u)
      << m.status().message();
}

TEST(Robot, OversizedTextIsRefusedWhole) {
  const std::string text(kMaxRobotFileBytes + 1, '#');
  const auto m = parse_robot(text, "big.robot");
  ASSERT_FALSE(m);
  EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find("big.robot: is 1048577 bytes long: at most 1048576"), std::string::npos)
      << m.status().message();
}

TEST(Robot, LoadRobotNamesThePath) {
  char tmpl[] = "/tmp/evo_robot_test_XXXXXX";
  const std::filesystem::path dir = mkdtemp(tmpl);
  const std::string path = dir / "bad.robot";
  std::ofstream(path) << "robot x\nbody a sphere 0.1 mass -1 at 0 0 1\n";
  const auto bad = load_robot(path);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message().rfind(path + ":2: body a: mass = -1", 0), 0u) << bad.status().message();

  const auto missing = load_robot((dir / "missing.robot").string());
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("missing.robot"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace evo
