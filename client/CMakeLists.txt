# evo_client: the small library that evoctl (and the dashboard's server side) share: channel, stub, errors,
# job files and presets, and the text of evod's messages.
add_library(evo_client STATIC evo_client.cpp format.cpp)
target_include_directories(evo_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(evo_client PUBLIC evo_proto evo_common evo_progress PRIVATE nlohmann_json::nlohmann_json)

# the presets: job files compiled in, in the order `evoctl submit --help` lists them
set(EVO_PRESETS humanoid-walk paper-humanoid-walk humanoid-goal quadruped-walk sphere)
set(EVO_PRESET_TABLE "")
set(EVO_PRESET_FILES "")
foreach(name IN LISTS EVO_PRESETS)
  set(file ${CMAKE_CURRENT_SOURCE_DIR}/presets/${name}.json)
  file(READ ${file} job)
  string(APPEND EVO_PRESET_TABLE "    {\"${name}\", R\"evo_preset(${job})evo_preset\"},\n")
  list(APPEND EVO_PRESET_FILES ${file})
endforeach()
configure_file(presets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/presets.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${EVO_PRESET_FILES})
target_sources(evo_client PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/presets.cpp)

add_subdirectory(dashboard)
add_subdirectory(python)

# evoctl: the command-line client of evod, and its dashboard. It links the simulation (evo_replay) on purpose,
# for `evoctl replay` and the dashboard's replays only, and nothing of the server's jobs, store or rpc
# (evo_server)
add_executable(evoctl evoctl.cpp)
target_link_libraries(evoctl PRIVATE evo_client evo_dashboard evo_replay evo_progress CLI11::CLI11)
