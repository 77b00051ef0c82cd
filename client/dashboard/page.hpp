// The dashboard's page: the front end of client/dashboard/web, built by Vite into one HTML file (scripts and
// styles inline) and compiled into the binaries that serve or write it (evo-dash, evoctl replay --html).
// A build without Node.js and npm has no page: page_built() is false and kPageMissing says why.
#pragma once

#include <string>
#include <string_view>

namespace evo::dashboard {

inline constexpr char kPageMissing[] =
    "this binary was built without the dashboard's page: Node.js and npm were missing, or the front end's "
    "packages were not installed (deploy/install-deps.sh installs both; then build again)";

// Whether this binary has the page.
bool page_built();

// The page's HTML (empty without it). Served as it is, it is the dashboard, talking to the API of
// dashboard/server.hpp.
std::string_view page_html();

// The page with a replay's scene (evo::replay_scene_json) inlined: the 3D view and the gait report of one
// champion, which opens in a browser with no server and no network.
std::string replay_page(std::string_view scene_json);

}  // namespace evo::dashboard
