// The robots compiled into every binary, for the physics tests.
#pragma once

#include <gtest/gtest.h>

#include <string_view>

#include "evo/robot.hpp"

namespace evo::testing {

// The built-in robot `name` (humanoid, quadruped); fails the test if it does not parse.
inline RobotModel shipped_robot(std::string_view name) {
  auto m = builtin_robot(name);
  EXPECT_TRUE(m) << m.status().message();
  return m ? *m : RobotModel{};
}

}  // namespace evo::testing
