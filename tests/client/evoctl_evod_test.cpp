// evoctl against a real evod on a loopback port: the commands a user types, their output and
// their exit codes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>

#include "evo/champion.hpp"
#include "evo_client.hpp"
#include "run_command.hpp"
#include "server/evod_process.hpp"

namespace evo {
namespace {

using testing::EvodProcess;
using testing::TempDir;

using testing::Outcome;

Outcome evoctl(const EvodProcess& evod, const std::string& args) {
  return testing::run_command(std::string(EVOCTL_PATH) + " " + args + " --server " + evod.address());
}

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

class EvoctlEvod : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(evod_.start()); }
  TempDir dir_;
  EvodProcess evod_{dir_.path() + "/state", {"--worker-threads", "2"}};
};

TEST_F(EvoctlEvod, ServerAndJsonGoBeforeTheSubcommandOrAfterIt) {
  const Outcome submitted = evoctl(evod_, "submit -q --preset sphere --generations 3");
  ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
  const std::string id = trimmed(submitted.output);
  const std::string evoctl_path = EVOCTL_PATH;
  const Outcome before = testing::run_command(evoctl_path + " --server " + evod_.address() + " --json status " + id);
  ASSERT_EQ(before.exit_code, 0) << before.output;
  EXPECT_NE(before.output.find("\"id\":\"" + id + "\""), std::string::npos) << before.output;
  const Outcome after = testing::run_command(evoctl_path + " status " + id + " --json --server " + evod_.address());
  ASSERT_EQ(after.exit_code, 0) << after.output;
  EXPECT_NE(after.output.find("\"id\":\"" + id + "\""), std::string::npos) << after.output;
}

TEST_F(EvoctlEvod, ARefusedSubmitPointsAtTheServerNotAtAJob) {
  // controllers on the GPU with the CPU backend: refused on every machine
  const Outcome refused = evoctl(evod_, "submit --task walk --robot quadruped --placement gpu --backend cpu");
  EXPECT_EQ(refused.exit_code, 4) << refused.output;
  EXPECT_NE(refused.output.find("FAILED_PRECONDITION: walk.placement = \"gpu\""), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("`evoctl info` shows what this server has"), std::string::npos) << refused.output;
  EXPECT_EQ(refused.output.find("evoctl status"), std::string::npos) << refused.output;
}

TEST_F(EvoctlEvod, SubmitWatchDownloadAndReplayAChampion) {
  const Outcome submitted = evoctl(evod_, "submit -q --preset sphere --generations 15 --population 12 --seed 3");
  ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
  const std::string id = trimmed(submitted.output);
  EXPECT_EQ(id, "job-000001");

  // watch from the start to the end: every 5th generation, then the budget; exit 0 for a succeeded job
  const Outcome watched = evoctl(evod_, "watch " + id + " --from 0 --every 5");
  EXPECT_EQ(watched.exit_code, 0) << watched.output;
  EXPECT_NE(watched.output.find("gen      5/15"), std::string::npos) << watched.output;
  EXPECT_NE(watched.output.find("15/15"), std::string::npos) << watched.output;
  EXPECT_NE(watched.output.find("100%"), std::string::npos) << watched.output;
  // by default a watch starts at the job's current generation: here, its last
  const Outcome live = evoctl(evod_, "watch " + id + " --every 5");
  EXPECT_EQ(live.exit_code, 0) << live.output;
  EXPECT_EQ(live.output.find("gen      5/15"), std::string::npos) << live.output;
  EXPECT_NE(live.output.find("15/15"), std::string::npos) << live.output;

  // status, history as CSV (a header and one row per generation 0..15), the listing
  const Outcome status = evoctl(evod_, "status " + id);
  EXPECT_EQ(status.exit_code, 0);
  EXPECT_NE(status.output.find("succeeded"), std::string::npos) << status.output;
  const Outcome csv = evoctl(evod_, "history " + id + " --csv");
  ASSERT_EQ(csv.exit_code, 0) << csv.output;
  EXPECT_EQ(std::count(csv.output.begin(), csv.output.end(), '\n'), 1 + 16) << csv.output;
  const Outcome listed = evoctl(evod_, "list");
  EXPECT_NE(listed.output.find(id), std::string::npos) << listed.output;

  // the champion downloads with its checksum verified and replays to its recorded fitness
  const std::string file = dir_.path() + "/sphere.champion.json";
  const Outcome champion = evoctl(evod_, "champion " + id + " -o " + file);
  ASSERT_EQ(champion.exit_code, 0) << champion.output;
  EXPECT_NE(champion.output.find("sha256"), std::string::npos) << champion.output;
  const auto record = read_champion(file);
  ASSERT_TRUE(record) << record.status().message();
  EXPECT_EQ(record->job_id, id);
  const Outcome replayed = evoctl(evod_, "replay " + file);
  EXPECT_EQ(replayed.exit_code, 0) << replayed.output;
  EXPECT_NE(replayed.output.find("identical"), std::string::npos) << replayed.output;
}

TEST_F(EvoctlEvod, ARobotFileErrorOrAnUnreadFlagIsRefusedBeforeAnythingIsSubmitted) {
  // line 3 is a body without its shape: the error names the file given and the line
  const std::string robot =
      dir_.write("broken.robot", "robot broken\nbody torso box 0.2 0.2 0.2 mass 1 at 0 0 1\nbody leg\n");
  const Outcome broken = evoctl(evod_, "submit --task walk --robot " + robot);
  EXPECT_EQ(broken.exit_code, client::kExitUsage) << broken.output;
  EXPECT_NE(broken.output.find("evoctl: " + robot + ":3: "), std::string::npos) << broken.output;
  EXPECT_EQ(broken.output.find("walk.robot_file"), std::string::npos) << broken.output;
  // a walk flag on an analytic task names the flag and why
  const Outcome unread = evoctl(evod_, "submit --task sphere --robot " + robot);
  EXPECT_EQ(unread.exit_code, client::kExitUsage) << unread.output;
  EXPECT_NE(unread.output.find("--robot sets walk.robot_file, which applies to task \"walk\" or \"goal\" only"),
            std::string::npos)
      << unread.output;
  const Outcome listed = evoctl(evod_, "list");
  EXPECT_EQ(listed.output.find("job-"), std::string::npos) << listed.output;
}

TEST_F(EvoctlEvod, CompareAndHistoryOfSeveralJobs) {
  std::vector<std::string> ids;
  for (const std::string population : {"12", "16"}) {
    const Outcome submitted =
        evoctl(evod_, "submit -q --preset sphere --generations 3 --seed 3 --population " + population);
    ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
    ids.push_back(trimmed(submitted.output));
    ASSERT_EQ(evoctl(evod_, "watch " + ids.back()).exit_code, 0);
  }
  // the one field that differs, and the results side by side
  const Outcome compared = evoctl(evod_, "compare " + ids[0] + " " + ids[1]);
  ASSERT_EQ(compared.exit_code, 0) << compared.output;
  EXPECT_NE(compared.output.find("FIELD          " + ids[0] + "  " + ids[1] + "\nes.population  12          16\n"),
            std::string::npos)
      << compared.output;
  EXPECT_EQ(compared.output.find("\nseed"), std::string::npos) << compared.output;
  EXPECT_NE(compared.output.find("\nstate            succeeded   succeeded\n"), std::string::npos) << compared.output;
  EXPECT_NE(compared.output.find("\ngeneration       3/3         3/3\n"), std::string::npos) << compared.output;

  // one CSV of both histories: one header, then each job's generations 0..3, the job first
  const Outcome csv = evoctl(evod_, "history " + ids[0] + " " + ids[1] + " --csv");
  ASSERT_EQ(csv.exit_code, 0) << csv.output;
  std::vector<std::string> lines;
  for (std::size_t at = 0, end; (end = csv.output.find('\n', at)) != std::string::npos; at = end + 1)
    lines.push_back(csv.output.substr(at, end - at));
  ASSERT_EQ(lines.size(), 1u + 2 * 4) << csv.output;
  EXPECT_EQ(lines[0].rfind("job,generation,", 0), 0u) << lines[0];
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(lines[1 + i].rfind(ids[i / 4] + "," + std::to_string(i % 4) + ",", 0), 0u) << lines[1 + i];
  }

  // a job that is not there: nothing printed, exit 3; compare needs two jobs
  const Outcome missing = evoctl(evod_, "history " + ids[0] + " job-999999 --csv");
  EXPECT_EQ(missing.exit_code, client::kExitNotFound) << missing.output;
  EXPECT_EQ(missing.output.find("generation"), std::string::npos) << missing.output;
  EXPECT_EQ(evoctl(evod_, "compare " + ids[0]).exit_code, client::kExitUsage);
}

TEST_F(EvoctlEvod, PauseResumeAndCancelChangeTheState) {
  const Outcome submitted =
      evoctl(evod_, "submit -q --task rastrigin --dimensions 20000 --population 31 --generations 5000 --threads 1");
  ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
  const std::string id = trimmed(submitted.output);
  EXPECT_EQ(evoctl(evod_, "pause " + id).exit_code, 0);
  // pausing takes effect after the current generation; then resume, and cancel for good
  for (int i = 0; i < 500 && evoctl(evod_, "status " + id).output.find("paused") == std::string::npos; ++i) {
    usleep(20000);
  }
  EXPECT_NE(evoctl(evod_, "status " + id).output.find("paused"), std::string::npos);
  const Outcome again = evoctl(evod_, "pause " + id);
  EXPECT_EQ(again.exit_code, client::kExitFailedPrecondition) << again.output;
  EXPECT_EQ(evoctl(evod_, "resume " + id).exit_code, 0);
  EXPECT_EQ(evoctl(evod_, "cancel " + id).exit_code, 0);
  const Outcome watched = evoctl(evod_, "watch " + id);
  EXPECT_EQ(watched.exit_code, client::kExitCancelled) << watched.output;
}

TEST_F(EvoctlEvod, ErrorsNameTheProblemAndExitWithTheirCode) {
  const Outcome bad = evoctl(evod_, "submit --preset sphere --population 1");
  EXPECT_EQ(bad.exit_code, client::kExitUsage) << bad.output;
  EXPECT_NE(bad.output.find("es.population = 1 is out of range"), std::string::npos) << bad.output;
  const Outcome unknown = evoctl(evod_, "status job-999999");
  EXPECT_EQ(unknown.exit_code, client::kExitNotFound) << unknown.output;
  EXPECT_NE(unknown.output.find("job-999999"), std::string::npos) << unknown.output;
  // nobody listens on port 1
  const Outcome down = testing::run_command(std::string(EVOCTL_PATH) + " info --server 127.0.0.1:1");
  EXPECT_EQ(down.exit_code, client::kExitUnavailable) << down.output;
  EXPECT_NE(down.output.find("is evod running?"), std::string::npos) << down.output;
}

}  // namespace
}  // namespace evo
