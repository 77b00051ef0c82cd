// The champions shipped in docs/champions: `evoctl replay` of each prints the gait report kept beside it
// (NAME.champion.json, NAME.gait.txt), which says it replays to its recorded fitness bit for bit and walks.
// A change of the simulation that alters a replay fails here.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "run_command.hpp"

namespace evo {
namespace {

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(ChampionDoc, EachShippedChampionReplaysAsItsGaitReportSaysAndWalks) {
  int champions = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(EVO_DOCS_DIR) + "/champions")) {
    const std::string file = e.path().string();
    const std::string suffix = ".champion.json";
    if (!file.ends_with(suffix)) continue;
    ++champions;
    const std::filesystem::path gait = file.substr(0, file.size() - suffix.size()) + ".gait.txt";
    const std::string command = std::string(EVOCTL_PATH) + " replay " + file;
    const testing::Outcome replay = testing::run_command(command);
    EXPECT_EQ(replay.exit_code, 0) << command << "\n" << replay.output;
    EXPECT_EQ(replay.output, read_text(gait)) << gait << " is not what `" << command << "` prints";
    EXPECT_NE(replay.output.find(": identical\n"), std::string::npos) << replay.output;
    EXPECT_NE(replay.output.find("\nverdict: it walks\n"), std::string::npos) << replay.output;
  }
  EXPECT_GT(champions, 0);
}

}  // namespace
}  // namespace evo
