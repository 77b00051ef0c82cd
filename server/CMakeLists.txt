# evo-run: runs one job in-process with the ES engine (no service), printing its progress.
add_executable(evo-run evo_run.cpp progress.cpp)
target_link_libraries(evo-run PRIVATE evo_kernels CLI11::CLI11 spdlog::spdlog)

# evo_sim: the physics of one robot episode (ODE worlds built from robot models)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
add_library(evo_sim STATIC sim/world.cpp)
target_include_directories(evo_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(evo_sim PUBLIC evo_common PkgConfig::ODE)
