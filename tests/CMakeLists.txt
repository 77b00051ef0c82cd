find_package(GTest REQUIRED)
include(GoogleTest)

# one test binary per source directory; GTEST_SKIP shows as "skipped" in ctest, never as passed
function(evo_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE evo_kernels GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(${name} PROPERTIES SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]" DISCOVERY_TIMEOUT 60)
endfunction()

evo_add_test(common_test
  common/champion_test.cpp
  common/hd_math_test.cpp
  common/job_spec_test.cpp
  common/parallel_test.cpp
  common/rng_test.cpp
  common/robot_test.cpp)
target_link_libraries(common_test PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(common_test PRIVATE EVO_ROBOTS_DIR="${PROJECT_SOURCE_DIR}/server/robots")
evo_add_test(kernels_test
  kernels/analytic_test.cpp
  kernels/checkpoint_test.cpp
  kernels/convergence_test.cpp
  kernels/distribution_engine_test.cpp
  kernels/elman_test.cpp
  kernels/engine_test.cpp
  kernels/merge_rank_test.cpp
  kernels/operators_test.cpp
  kernels/step_report_test.cpp)
evo_add_test(server_test server/evo_run_test.cpp)
target_compile_definitions(server_test PRIVATE EVO_RUN_PATH="$<TARGET_FILE:evo-run>" EVOCTL_PATH="$<TARGET_FILE:evoctl>"
  EVOD_PATH="$<TARGET_FILE:evod>")
add_dependencies(server_test evo-run evoctl evod)
evo_add_test(evod_test server/evod_test.cpp server/job_store_test.cpp)
target_link_libraries(evod_test PRIVATE evo_server evo_replay)
target_compile_definitions(evod_test PRIVATE EVOD_PATH="$<TARGET_FILE:evod>" EVOCTL_PATH="$<TARGET_FILE:evoctl>")
add_dependencies(evod_test evod evoctl)
evo_add_test(sim_test server/episode_test.cpp server/gait_report_test.cpp server/lockstep_pool_test.cpp server/walk_task_test.cpp
  server/world_test.cpp)
target_link_libraries(sim_test PRIVATE evo_sim)
evo_add_test(client_test client/champion_doc_test.cpp client/evoctl_evod_test.cpp client/evoctl_test.cpp
  client/job_spec_doc_test.cpp)
target_link_libraries(client_test PRIVATE evo_client)
target_compile_definitions(client_test PRIVATE EVOD_PATH="$<TARGET_FILE:evod>" EVOCTL_PATH="$<TARGET_FILE:evoctl>"
  EVO_DOCS_DIR="${PROJECT_SOURCE_DIR}/docs" EVO_PRESETS_DIR="${PROJECT_SOURCE_DIR}/client/presets")
add_dependencies(client_test evod evoctl)
evo_add_test(dashboard_test dashboard/dashboard_test.cpp)
target_link_libraries(dashboard_test PRIVATE evo_dashboard PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
target_compile_definitions(dashboard_test PRIVATE EVOD_PATH="$<TARGET_FILE:evod>")
add_dependencies(dashboard_test evod)
# the page in a real browser against a real evod (Debian's chromium, playwright-core from the page's packages);
# exit code 77 (no browser) shows as skipped
if(EVO_HAVE_DASHBOARD_PAGE)
  add_test(NAME DashboardE2E.ThePageShowsAJobLiveItsChampionWalkingAndReplaysOffline
    COMMAND ${EVO_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard/dashboard_e2e.mjs)
  set_tests_properties(DashboardE2E.ThePageShowsAJobLiveItsChampionWalkingAndReplaysOffline PROPERTIES
    SKIP_RETURN_CODE 77 TIMEOUT 300
    ENVIRONMENT "EVOD=$<TARGET_FILE:evod>;EVOCTL=$<TARGET_FILE:evoctl>;EVO_WEB_DIR=${PROJECT_SOURCE_DIR}/client/dashboard/web;EVO_SCREENSHOTS=${CMAKE_CURRENT_BINARY_DIR}/dashboard-screenshots")
endif()
# the Python client (client/python) against a real evod; exit code 77 (no python3-grpcio) shows as skipped
add_test(NAME PythonClient.SubmitsWatchesAndDownloadsFromARealEvod
  COMMAND ${EVO_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/client/python/evo_client_test.py)
set_tests_properties(PythonClient.SubmitsWatchesAndDownloadsFromARealEvod PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300
  ENVIRONMENT "EVOD=$<TARGET_FILE:evod>;PYTHONPATH=${EVO_PYTHON_PACKAGE_ROOT};EVO_EXAMPLES_DIR=${PROJECT_SOURCE_DIR}/client/python/examples;EVO_ROBOTS_DIR=${PROJECT_SOURCE_DIR}/server/robots;CMAKE_COMMAND=${CMAKE_COMMAND};EVO_BUILD_DIR=${PROJECT_BINARY_DIR};EVO_PYTHON_INSTALL_DIR=${EVO_PYTHON_INSTALL_DIR}")
if(EVO_HAVE_CUDA)
  evo_add_test(kernels_cuda_test kernels/distribution_engine_cuda_test.cpp kernels/elman_cuda_test.cpp
    kernels/engine_cuda_test.cpp)
  target_link_libraries(kernels_cuda_test PRIVATE CUDA::cudart_static)
  evo_add_test(sim_cuda_test server/lockstep_cuda_test.cpp)
  target_include_directories(sim_cuda_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/kernels)
  target_link_libraries(sim_cuda_test PRIVATE evo_sim CUDA::cudart_static)
endif()

add_subdirectory(bench)
