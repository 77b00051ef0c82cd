# Benchmarks (run on the GPU machine; see docs/PERFORMANCE.md).

# physics: scaling, steppers, controller share (no CUDA needed); the GPU controller loop (CUDA)
add_executable(physics_bench physics_bench.cpp physics_bench_common.cpp physics_bench_scaling.cpp
  physics_bench_steppers.cpp physics_bench_share.cpp physics_bench_loop.cpp)
target_link_libraries(physics_bench PRIVATE evo_sim CLI11::CLI11 nlohmann_json::nlohmann_json)
if(EVO_HAVE_CUDA)
  target_link_libraries(physics_bench PRIVATE CUDA::cudart_static)  # part 4 uploads its genomes
endif()

# checkpoint encode, decode, write and read throughput (no CUDA needed)
find_package(benchmark CONFIG REQUIRED)
add_executable(checkpoint_bench checkpoint_bench.cpp)
target_link_libraries(checkpoint_bench PRIVATE evo_kernels benchmark::benchmark)

# GPU benchmarks: built only with CUDA
if(EVO_HAVE_CUDA)
  add_executable(es_generation_bench es_generation_bench.cpp)
  target_link_libraries(es_generation_bench PRIVATE evo_kernels CLI11::CLI11 CUDA::cudart_static)
  add_executable(elman_bench elman_bench.cpp)
  target_link_libraries(elman_bench PRIVATE evo_kernels CUDA::cudart_static)
  add_executable(layout_bench layout_bench.cu)
  target_link_libraries(layout_bench PRIVATE evo_common)
endif()

# time to a walker: a preset from a clean start until its champion passes the walking check (no CUDA needed)
add_executable(walker_bench walker_bench.cpp)
target_link_libraries(walker_bench PRIVATE evo_server evo_client CLI11::CLI11 nlohmann_json::nlohmann_json)

# what open dashboard pages cost evod and the dashboard: N event streams of one running job (no CUDA needed)
add_executable(dashboard_load dashboard_load.cpp)
target_link_libraries(dashboard_load PRIVATE evo_common PkgConfig::HTTPLIB CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(dashboard_load PRIVATE EVOD_PATH="$<TARGET_FILE:evod>" EVOCTL_PATH="$<TARGET_FILE:evoctl>")
add_dependencies(dashboard_load evod evoctl)
