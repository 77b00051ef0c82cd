# Host/device-neutral code shared by every part of evo.
add_library(evo_common STATIC
  evo/analytic.cpp
  evo/champion.cpp
  evo/job_spec.cpp
  evo/log.cpp
  evo/robot.cpp
  evo/status.cpp)
target_include_directories(evo_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(evo_common PUBLIC Random123 Threads::Threads PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog)
