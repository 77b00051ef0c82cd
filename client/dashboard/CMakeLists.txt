# The web dashboard: its page (web/, TypeScript built by Vite into one HTML file, when Node.js, npm and the
# front end's packages are here), the page compiled in (evo_dashboard_page, also for evoctl replay --html),
# and the server that serves it over evod's API (evo_dashboard).
find_program(EVO_NODE node)
find_program(EVO_NPM npm)
set(web ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(page ${CMAKE_CURRENT_BINARY_DIR}/web/index.html)

add_library(evo_dashboard_page STATIC page.cpp)
target_include_directories(evo_dashboard_page PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
if(EVO_NODE AND EVO_NPM AND EXISTS ${web}/node_modules/.package-lock.json)
  file(GLOB_RECURSE web_sources CONFIGURE_DEPENDS ${web}/src/*)
  add_custom_command(OUTPUT ${page}
    COMMAND ${EVO_NPM} run --silent build -- --outDir ${CMAKE_CURRENT_BINARY_DIR}/web --emptyOutDir
    DEPENDS ${web_sources} ${web}/index.html ${web}/vite.config.ts ${web}/tsconfig.json ${web}/package-lock.json
    WORKING_DIRECTORY ${web}
    COMMENT "Building the dashboard's page (TypeScript, Vite)"
    VERBATIM)
  add_custom_target(evo_dashboard_web DEPENDS ${page})
  add_dependencies(evo_dashboard_page evo_dashboard_web)
  set_source_files_properties(page.cpp PROPERTIES OBJECT_DEPENDS ${page})
  target_compile_definitions(evo_dashboard_page PRIVATE EVO_DASHBOARD_PAGE_FILE="${page}")
  set(EVO_HAVE_DASHBOARD_PAGE ON CACHE INTERNAL "whether the dashboard page is built")
  message(STATUS "dashboard: the page is built from client/dashboard/web")
else()
  set(EVO_HAVE_DASHBOARD_PAGE OFF CACHE INTERNAL "whether the dashboard page is built")
  message(WARNING "dashboard: the page is MISSING (Node.js, npm or client/dashboard/web/node_modules not found: "
                  "deploy/install-deps.sh installs them); evoctl dashboard serves the API only and evoctl replay "
                  "--html says so")
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
add_library(evo_dashboard STATIC feeds.cpp server.cpp)
target_link_libraries(evo_dashboard PUBLIC evo_client evo_dashboard_page PRIVATE evo_replay PkgConfig::HTTPLIB
  nlohmann_json::nlohmann_json)
