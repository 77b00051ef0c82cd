# Host/device-neutral code shared by every part of evo.
add_library(evo_common STATIC
  evo/analytic.cpp
  evo/atomic_file.cpp
  evo/command_line.cpp
  evo/grpc_status.cpp
  evo/champion.cpp
  evo/job_spec.cpp
  evo/log.cpp
  evo/robot.cpp
  evo/robot_parser.cpp
  evo/robot_task.cpp
  evo/sha256.cpp
  evo/spec_flags.cpp
  evo/spec_rules.cpp
  evo/status.cpp)
target_include_directories(evo_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# the one definition of the version: project() in the top-level CMakeLists.txt
set_property(SOURCE evo/champion.cpp APPEND PROPERTY COMPILE_DEFINITIONS EVO_VERSION="${PROJECT_VERSION}")

# the shipped robot files, compiled in so that binaries know them by name
file(READ ${PROJECT_SOURCE_DIR}/server/robots/humanoid.robot EVO_ROBOT_HUMANOID)
file(READ ${PROJECT_SOURCE_DIR}/server/robots/quadruped.robot EVO_ROBOT_QUADRUPED)
configure_file(evo/builtin_robots.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/builtin_robots.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/server/robots/humanoid.robot ${PROJECT_SOURCE_DIR}/server/robots/quadruped.robot)
target_sources(evo_common PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/builtin_robots.cpp)
find_package(OpenSSL REQUIRED)
target_link_libraries(evo_common PUBLIC evo_proto Random123 Threads::Threads fmt::fmt CLI11::CLI11
  PRIVATE OpenSSL::Crypto nlohmann_json::nlohmann_json spdlog::spdlog)

# evo_progress: the one-line progress display of a running job, shared by evo-run and evoctl watch
add_library(evo_progress STATIC evo/progress.cpp)
target_link_libraries(evo_progress PUBLIC evo_proto evo_common)
