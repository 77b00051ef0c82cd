# evo-run: runs one job in-process with the ES engine (no service), printing its progress.
add_executable(evo-run evo_run.cpp progress.cpp replay.cpp)
target_link_libraries(evo-run PRIVATE evo_kernels evo_sim CLI11::CLI11 spdlog::spdlog)

# evo_sim: robot episodes (ODE worlds built from robot models, Elman controllers) and the worker pool
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
add_library(evo_sim STATIC sim/episode.cpp sim/walk_task.cpp sim/world.cpp sim/worker_pool.cpp)
target_include_directories(evo_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(evo_sim PUBLIC evo_common evo_kernels PkgConfig::ODE)
