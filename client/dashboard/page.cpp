#include "dashboard/page.hpp"

namespace evo::dashboard {
namespace {

// Where the page carries a replay's scene: the JSON goes between this tag and its </script>.
constexpr std::string_view kSceneTag = R"(<script type="application/json" id="evo-replay">)";

}  // namespace
}  // namespace evo::dashboard

#ifdef EVO_DASHBOARD_PAGE_FILE
// the built page, as bytes of this object file
asm(".section .rodata\n"
    ".balign 16\n"
    ".global evo_dashboard_page_begin\n"
    ".hidden evo_dashboard_page_begin\n"
    "evo_dashboard_page_begin:\n"
    ".incbin \"" EVO_DASHBOARD_PAGE_FILE "\"\n"
    ".global evo_dashboard_page_end\n"
    ".hidden evo_dashboard_page_end\n"
    "evo_dashboard_page_end:\n"
    ".byte 0\n"
    ".previous\n");
extern "C" const char evo_dashboard_page_begin[];
extern "C" const char evo_dashboard_page_end[];
#endif

namespace evo::dashboard {

bool page_built() { return !page_html().empty(); }

std::string_view page_html() {
#ifdef EVO_DASHBOARD_PAGE_FILE
  return {evo_dashboard_page_begin, static_cast<std::size_t>(evo_dashboard_page_end - evo_dashboard_page_begin)};
#else
  return {};
#endif
}

std::string replay_page(std::string_view scene_json) {
  std::string page(page_html());
  const std::size_t at = page.find(kSceneTag);
  if (at == std::string::npos) return page;
  // "</" would end the script element early; "<\/" is the same JSON
  std::string scene;
  scene.reserve(scene_json.size());
  for (std::size_t i = 0; i < scene_json.size(); ++i) {
    scene += scene_json[i];
    if (scene_json[i] == '<' && i + 1 < scene_json.size() && scene_json[i + 1] == '/') scene += '\\';
  }
  page.insert(at + kSceneTag.size(), scene);
  return page;
}

}  // namespace evo::dashboard
