// evo-run end to end: bad input is refused with the field named, and a run's champion
// file re-evaluates to exactly the fitness it records.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "evo/champion.hpp"
#include "run_command.hpp"
#include "tasks/analytic.hpp"

namespace evo {
namespace {

using testing::Outcome;

Outcome run_evo(const std::string& args) { return testing::run_command(std::string(EVO_RUN_PATH) + " " + args); }

// evoctl replay needs no server: it re-simulates an evo-run champion
Outcome run_evoctl(const std::string& args) { return testing::run_command(std::string(EVOCTL_PATH) + " " + args); }

TEST(EvoRun, BadInputExitsWithStatus2NamingTheField) {
  const Outcome r = run_evo("--backend cpu --population 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("es.population = 1 is out of range"), std::string::npos) << r.output;
  const Outcome t = run_evo("--backend cpu --task nosuch");
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.output.find("task = \"nosuch\""), std::string::npos) << t.output;
  // a flag that the job would not read
  const Outcome unread = run_evo("--backend cpu --hidden 8");
  EXPECT_EQ(unread.exit_code, 2);
  EXPECT_NE(unread.output.find("--hidden sets walk.hidden, which applies to task \"walk\" or \"goal\" only"),
            std::string::npos)
      << unread.output;
}

// A flag no program knows, a flag without its value, an option out of its range: every evo binary exits with
// the documented usage code 2 and says what was wrong; --help exits 0.
TEST(EvoRun, EveryBinaryExitsWithStatus2OnABadCommandLine) {
  for (const std::string binary : {std::string(EVO_RUN_PATH), std::string(EVOD_PATH), std::string(EVOCTL_PATH) + " list"}) {
    const Outcome unknown = testing::run_command(binary + " --no-such-flag");
    EXPECT_EQ(unknown.exit_code, 2) << binary << ": " << unknown.output;
    EXPECT_NE(unknown.output.find("--no-such-flag"), std::string::npos) << binary << ": " << unknown.output;
    const Outcome help = testing::run_command(binary + " --help");
    EXPECT_EQ(help.exit_code, 0) << binary << ": " << help.output;
  }
  const Outcome range = testing::run_command(std::string(EVOD_PATH) + " --checkpoint-every 0");
  EXPECT_EQ(range.exit_code, 2) << range.output;
  EXPECT_NE(range.output.find("--checkpoint-every"), std::string::npos) << range.output;
  const Outcome value = run_evo("--generations");
  EXPECT_EQ(value.exit_code, 2) << value.output;
}

// --help reads for people: each option's argument by its type name, its limits in words, no CLI11 validator
// names ("INT:NONNEGATIVE", "INT:INT in [4 - 65536]")
TEST(EvoRun, HelpShowsNoParserInternals) {
  const std::string evoctl = EVOCTL_PATH;
  for (const std::string& command :
       {std::string(EVO_RUN_PATH) + " --help", evoctl + " submit --help", evoctl + " watch --help",
        evoctl + " history --help", evoctl + " champion --help", evoctl + " dashboard --help"}) {
    const Outcome help = testing::run_command(command);
    ASSERT_EQ(help.exit_code, 0) << command << ": " << help.output;
    for (const char* internal : {"INT:", "NUMBER:", "TEXT:", "FLOAT:", "ENUM", "->"}) {
      EXPECT_EQ(help.output.find(internal), std::string::npos) << command << " shows " << internal << ":\n"
                                                               << help.output;
    }
  }
  const Outcome dashboard = testing::run_command(evoctl + " dashboard --help");
  EXPECT_NE(dashboard.output.find("--max-connections INT=256"), std::string::npos) << dashboard.output;
  EXPECT_NE(dashboard.output.find("in [4, 65536]"), std::string::npos) << dashboard.output;
}

// A typo of a flag or a subcommand is named first, with the nearest name that exists, whatever CLI11 would
// have complained of (here the "10" taken for a job file beside --preset).
TEST(EvoRun, ATypoIsNamedWithTheNearestFlagOrCommand) {
  const std::string evoctl = EVOCTL_PATH;
  const std::pair<std::string, std::string> cases[] = {
      {evoctl + " submit --preset sphere --popultion 10", "unknown flag --popultion (did you mean --population?)"},
      {evoctl + " stauts job-000001", "unknown command stauts (did you mean status?)"},
      {evoctl + " --sever 127.0.0.1:1 list", "unknown flag --sever (did you mean --server?)"},
      {std::string(EVOD_PATH) + " --listn 127.0.0.1:0", "unknown flag --listn (did you mean --listen?)"},
      {std::string(EVO_RUN_PATH) + " --generatoins 5", "unknown flag --generatoins (did you mean --generations?)"},
      {evoctl + " list --zzzzzzzz", "unknown flag --zzzzzzzz\n"},  // nothing near it: no guess
  };
  for (const auto& [command, said] : cases) {
    const Outcome r = testing::run_command(command);
    EXPECT_EQ(r.exit_code, 2) << command << ": " << r.output;
    EXPECT_NE(r.output.find(said), std::string::npos) << command << ": " << r.output;
  }
}

TEST(EvoRun, ChampionFileReevaluatesToItsRecordedFitness) {
  char tmpl[] = "/tmp/evo_run_test_XXXXXX";
  const std::filesystem::path dir = mkdtemp(tmpl);
  const std::string path = dir / "champion.json";
  const Outcome r =
      run_evo("--backend cpu --task rosenbrock --dimensions 9 --generations 40 --every 20 --champion " + path);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("gen     40/40"), std::string::npos) << r.output;  // progress reached the budget
  const auto champ = read_champion(path);
  ASSERT_TRUE(champ) << champ.status().message();
  EXPECT_EQ(champ->spec.task(), "rosenbrock");
  ASSERT_EQ(champ->genes.size(), 9u);
  const int row = 0;
  float fitness = 0.0f;
  ThreadPool one(1);
  tasks::evaluate_analytic_ref(AnalyticFunction::kRosenbrock, {champ->genes.data(), 9, 9, &row, 1}, &fitness, one);
  EXPECT_EQ(std::memcmp(&fitness, &champ->fitness, sizeof fitness), 0) << fitness << " vs " << champ->fitness;
  // it has no motion: asking for its trajectory or its 3D replay is refused, naming the flag, and writes nothing
  for (const std::string flag : {"--trajectory", "--html"}) {
    const std::string out = dir / "motion";
    const Outcome replay = run_evoctl("replay " + path + " " + flag + " " + out);
    EXPECT_EQ(replay.exit_code, 2) << replay.output;
    EXPECT_NE(replay.output.find(flag + ": only a robot champion"), std::string::npos) << replay.output;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
  std::filesystem::remove_all(dir);
}

TEST(EvoRun, ReplayReproducesAWalkChampionAndWritesItsTrajectory) {
  char tmpl[] = "/tmp/evo_replay_test_XXXXXX";
  const std::filesystem::path dir = mkdtemp(tmpl);
  const std::string champion = dir / "walker.json";
  const std::string trajectory = dir / "walker.csv";
  const Outcome run = run_evo(
      "--backend cpu --task walk --hidden 4 --episode-seconds 1 --population 10 "
      "--generations 3 --champion " +
      champion);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const Outcome replay = run_evoctl("replay " + champion + " --trajectory " + trajectory);
  ASSERT_EQ(replay.exit_code, 0) << replay.output;
  EXPECT_NE(replay.output.find(": identical"), std::string::npos) << replay.output;
  // one row per body (12) per frame, after the header; frame 0 is the standing pose
  long long frames = 0;
  const auto at = replay.output.find("trajectory: ");
  ASSERT_NE(at, std::string::npos) << replay.output;
  frames = std::stoll(replay.output.substr(at + 12));
  std::ifstream csv(trajectory);
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "step,time,body,x,y,z,qw,qx,qy,qz");
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("0,0.000000,torso,0,0,2.1,", 0), 0u) << line;
  long long rows = 1;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 12 * frames);
  EXPECT_FALSE(std::filesystem::exists(trajectory + ".tmp"));
  // a champion whose recorded fitness was altered is reported as different
  std::ifstream in(champion);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto f = text.find("\"fitness\": ");
  ASSERT_NE(f, std::string::npos);
  const auto end = text.find_first_of(",\n", f);
  text.replace(f, end - f, "\"fitness\": 12345.5");  // a distance no 1 s episode walks
  std::ofstream(champion) << text;
  const Outcome tampered = run_evoctl("replay " + champion);
  EXPECT_EQ(tampered.exit_code, 1) << tampered.output;
  EXPECT_NE(tampered.output.find("DIFFERENT"), std::string::npos) << tampered.output;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace evo
