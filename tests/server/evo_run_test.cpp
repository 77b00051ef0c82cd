// evo-run end to end: bad input is refused with the field named, and a run's champion
// file re-evaluates to exactly the fitness it records.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "evo/champion.hpp"
#include "tasks/analytic.hpp"

namespace evo {
namespace {

struct Outcome {
  int exit_code;
  std::string output;  // stdout and stderr
};

Outcome run_evo(const std::string& args) {
  const std::string command = std::string(EVO_RUN_PATH) + " " + args + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  Outcome r{-1, ""};
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe)) r.output += buf.data();
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(EvoRun, BadInputExitsWithStatus2NamingTheField) {
  const Outcome r = run_evo("--backend cpu --population 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("es.population = 1 is out of range"), std::string::npos) << r.output;
  const Outcome t = run_evo("--backend cpu --task nosuch");
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.output.find("task = \"nosuch\""), std::string::npos) << t.output;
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
  EXPECT_EQ(champ->spec.task, "rosenbrock");
  ASSERT_EQ(champ->genes.size(), 9u);
  const int row = 0;
  float fitness = 0.0f;
  tasks::evaluate_analytic_ref(AnalyticFunction::kRosenbrock, {champ->genes.data(), 9, 9, &row, 1}, &fitness, 1);
  EXPECT_EQ(std::memcmp(&fitness, &champ->fitness, sizeof fitness), 0) << fitness << " vs " << champ->fitness;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace evo
