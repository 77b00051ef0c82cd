# evo-run: runs one job in-process with the ES engine (no service), printing its progress.
add_executable(evo-run evo_run.cpp progress.cpp)
target_link_libraries(evo-run PRIVATE evo_kernels CLI11::CLI11 spdlog::spdlog)
