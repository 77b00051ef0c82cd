// evoctl against a real evod on a loopback port: the commands a user types, their output and
// their exit codes.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <string>
#include <vector>
#include <tuple>

#include "evo/champion.hpp"
#include "evo/robot.hpp"
#include "evo/status.hpp"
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

TEST_F(EvoctlEvod, ExtendRunsAFinishedJobFurther) {
  const Outcome submitted = evoctl(evod_, "submit -q --task sphere --dimensions 8 --population 10 --generations 6");
  ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
  const std::string id = trimmed(submitted.output);
  ASSERT_EQ(evoctl(evod_, "watch " + id).exit_code, 0);
  const Outcome bare = evoctl(evod_, "extend " + id);
  EXPECT_EQ(bare.exit_code, client::kExitUsage) << bare.output;
  EXPECT_NE(bare.output.find("--generations"), std::string::npos) << bare.output;
  const Outcome reached = evoctl(evod_, "extend " + id + " --generations 6");
  EXPECT_EQ(reached.exit_code, client::kExitFailedPrecondition) << reached.output;
  const Outcome extended = evoctl(evod_, "extend " + id + " --generations 9");
  ASSERT_EQ(extended.exit_code, 0) << extended.output;
  EXPECT_NE(extended.output.find("continues from generation 6"), std::string::npos) << extended.output;
  ASSERT_EQ(evoctl(evod_, "watch " + id).exit_code, 0);
  const Outcome status = evoctl(evod_, "status --json " + id);
  EXPECT_NE(status.output.find("\"generation\":\"9\""), std::string::npos) << status.output;
}

// The line of `output` that holds `id`, or "" when none does.
std::string row_of(const std::string& output, const std::string& id) {
  const std::size_t at = output.find(id);
  if (at == std::string::npos) return "";
  const std::size_t start = output.rfind('\n', at) == std::string::npos ? 0 : output.rfind('\n', at) + 1;
  return output.substr(start, output.find('\n', at) - start);
}

TEST_F(EvoctlEvod, LabelArchiveAndDeleteTidyTheJobList) {
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    const Outcome submitted = evoctl(evod_, "submit -q --preset sphere --generations 3 --population 8");
    ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
    ids.push_back(trimmed(submitted.output));
    ASSERT_EQ(evoctl(evod_, "watch " + ids.back()).exit_code, 0);
  }

  // labels: set, change and remove; refused as at submit
  const Outcome set = evoctl(evod_, "label " + ids[0] + " team=legs trial=2");
  ASSERT_EQ(set.exit_code, 0) << set.output;
  EXPECT_EQ(trimmed(set.output), ids[0] + " labels: team=legs, trial=2");
  const Outcome removed = evoctl(evod_, "label " + ids[0] + " team=arms --remove trial");
  ASSERT_EQ(removed.exit_code, 0) << removed.output;
  EXPECT_EQ(trimmed(removed.output), ids[0] + " labels: team=arms");
  const Outcome bad = evoctl(evod_, "label " + ids[0] + " Team=x");
  EXPECT_EQ(bad.exit_code, client::kExitUsage) << bad.output;
  EXPECT_NE(bad.output.find("labels key \"Team\" is not valid"), std::string::npos) << bad.output;
  EXPECT_EQ(evoctl(evod_, "label " + ids[0]).exit_code, client::kExitUsage);
  EXPECT_NE(row_of(evoctl(evod_, "list").output, ids[0]).find("team=arms"), std::string::npos);
  EXPECT_NE(row_of(evoctl(evod_, "list --label team=arms").output, ids[0]).find("team=arms"), std::string::npos);

  // archive: hidden from the list unless asked for
  const Outcome archived = evoctl(evod_, "archive " + ids[1]);
  ASSERT_EQ(archived.exit_code, 0) << archived.output;
  EXPECT_EQ(trimmed(archived.output), "archived " + ids[1] + " (succeeded)");
  EXPECT_NE(evoctl(evod_, "status " + ids[1]).output.find("archived:"), std::string::npos);
  EXPECT_EQ(evoctl(evod_, "status " + ids[0]).output.find("archived:"), std::string::npos);
  const std::string plain = evoctl(evod_, "list").output;
  EXPECT_EQ(row_of(plain, ids[1]), "") << plain;
  EXPECT_NE(row_of(plain, ids[0]), "") << plain;
  const std::string only = evoctl(evod_, "list --archived").output;
  EXPECT_NE(row_of(only, ids[1]).find("succeeded, archived"), std::string::npos) << only;
  EXPECT_EQ(row_of(only, ids[0]), "") << only;
  const std::string all = evoctl(evod_, "list --include-archived").output;
  for (const auto& id : ids) EXPECT_NE(row_of(all, id), "") << all;
  EXPECT_EQ(evoctl(evod_, "list --archived --include-archived").exit_code, client::kExitUsage);

  // delete: several at once; an unknown one is said and the others still go
  const Outcome deleted = evoctl(evod_, "delete " + ids[2] + " job-999999 " + ids[1]);
  EXPECT_EQ(deleted.exit_code, client::kExitNotFound) << deleted.output;
  EXPECT_NE(deleted.output.find("deleted " + ids[2] + " (succeeded)"), std::string::npos) << deleted.output;
  EXPECT_NE(deleted.output.find("deleted " + ids[1] + " (succeeded)"), std::string::npos) << deleted.output;
  EXPECT_NE(deleted.output.find("NOT_FOUND"), std::string::npos) << deleted.output;
  EXPECT_EQ(evoctl(evod_, "status " + ids[2]).exit_code, client::kExitNotFound);
  EXPECT_EQ(evoctl(evod_, "history " + ids[1]).exit_code, client::kExitNotFound);
  EXPECT_EQ(row_of(evoctl(evod_, "list --include-archived").output, ids[2]), "");

  // a live job is not deleted: the hint says to cancel it
  const Outcome live =
      evoctl(evod_, "submit -q --task rastrigin --dimensions 20000 --population 31 --generations 5000");
  ASSERT_EQ(live.exit_code, 0) << live.output;
  const std::string id = trimmed(live.output);
  const Outcome refused = evoctl(evod_, "delete " + id);
  EXPECT_EQ(refused.exit_code, client::kExitFailedPrecondition) << refused.output;
  EXPECT_NE(refused.output.find("cancel it first"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("`evoctl cancel " + id + "`"), std::string::npos) << refused.output;
  EXPECT_EQ(evoctl(evod_, "archive " + id).exit_code, client::kExitFailedPrecondition);
  EXPECT_EQ(evoctl(evod_, "cancel " + id).exit_code, 0);
}

TEST_F(EvoctlEvod, ListSortsByTheOrderAskedAndShowsEachJobsRobot) {
  // budgets of 4, 9 and 2 generations
  std::vector<std::string> ids;
  for (const char* generations : {"4", "9", "2"}) {
    const Outcome submitted =
        evoctl(evod_, std::string("submit -q --preset sphere --population 8 --generations ") + generations);
    ASSERT_EQ(submitted.exit_code, 0) << submitted.output;
    ids.push_back(trimmed(submitted.output));
    ASSERT_EQ(evoctl(evod_, "watch " + ids.back()).exit_code, 0);
  }
  const auto order = [&](const std::string& args) {
    const std::string out = evoctl(evod_, "list " + args).output;
    std::vector<std::string> sorted = ids;
    std::sort(sorted.begin(), sorted.end(),
              [&](const std::string& a, const std::string& b) { return out.find(a) < out.find(b); });
    return sorted;
  };
  EXPECT_EQ(order(""), ids);
  EXPECT_EQ(order("--sort generation"), (std::vector<std::string>{ids[1], ids[0], ids[2]}));
  EXPECT_EQ(order("--sort generation --reverse"), (std::vector<std::string>{ids[2], ids[0], ids[1]}));
  EXPECT_EQ(order("--sort created --reverse"), (std::vector<std::string>{ids[2], ids[1], ids[0]}));
  const Outcome bad = evoctl(evod_, "list --sort best");
  EXPECT_EQ(bad.exit_code, client::kExitUsage) << bad.output;
  EXPECT_NE(bad.output.find("--sort = \"best\""), std::string::npos) << bad.output;

  // a robot job's row names its robot (known at submit), an analytic one's none
  const Outcome walker = evoctl(evod_, "submit -q --task walk --robot quadruped --population 4 --generations 1000");
  ASSERT_EQ(walker.exit_code, 0) << walker.output;
  const std::string walk_id = trimmed(walker.output);
  const std::string listed = evoctl(evod_, "list").output;
  EXPECT_NE(row_of(listed, walk_id).find(" quadruped "), std::string::npos) << listed;
  EXPECT_EQ(row_of(listed, ids[0]).find("quadruped"), std::string::npos) << listed;
  EXPECT_EQ(evoctl(evod_, "cancel " + walk_id).exit_code, 0);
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

// bodies too light or small for ODE, which aborted evod once the job ran, are refused at submission
TEST_F(EvoctlEvod, ARobotBeyondOdesLimitsIsRefusedAndEvodKeepsRunning) {
  auto quadruped = builtin_robot_text("quadruped");
  ASSERT_TRUE(quadruped);
  for (const auto& [from, to, message] : {
           std::tuple{"capsule radius 0.04 length 0.3            mass 0.5  at 0.3 0.2 0.19",
                      "sphere 1e-10 mass 0.5 at 0.3 0.2 0.19",
                      "radius = 1e-10 is out of range: must be in [0.001, 10] m"},
           std::tuple{"mass 0.5  at 0.3 0.2 0.19", "mass 1e-20  at 0.3 0.2 0.19",
                      "mass = 1e-20 is out of range: must be in [0.001, 1000] kg"},
       }) {
    std::string text(*quadruped);
    const std::size_t at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, std::string_view(from).size(), to);
    const std::string robot = dir_.write("tiny.robot", text);
    const Outcome submit = evoctl(evod_, "submit --preset quadruped-walk --generations 2 --robot " + robot);
    EXPECT_EQ(submit.exit_code, client::kExitUsage) << submit.output;
    // evoctl parses the file first and names it; evod, sent the text, names the field
    EXPECT_NE(submit.output.find(robot + ":17: body shank_fl: "), std::string::npos) << submit.output;
    EXPECT_NE(submit.output.find(message), std::string::npos) << submit.output;
    v1::JobSpec spec;
    spec.set_task("walk");
    spec.mutable_walk()->set_robot_file(text);
    v1::Job job;
    const grpc::Status sent = evod_.stub().SubmitJob(testing::context_for(10).get(), spec, &job);
    EXPECT_EQ(sent.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << sent.error_message();
    EXPECT_NE(sent.error_message().find("walk.robot_file:17: body shank_fl: " + std::string(message)),
              std::string::npos)
        << sent.error_message();
  }
  EXPECT_EQ(evoctl(evod_, "info").exit_code, 0);
}

// a value of any length is echoed cut short, so that the error still fits gRPC's metadata, and a
// name or label with control characters is refused with them escaped
TEST_F(EvoctlEvod, ErrorsQuoteValuesShortAndEscaped) {
  const Outcome long_robot = evoctl(evod_, "submit --preset humanoid-walk --robot " + std::string(20000, 'a'));
  EXPECT_EQ(long_robot.exit_code, client::kExitUsage) << long_robot.output.substr(0, 500);
  EXPECT_NE(long_robot.output.find("walk.robot = \"" + std::string(kMaxQuotedBytes, 'a') + "...\" (20000 bytes)"),
            std::string::npos)
      << long_robot.output.substr(0, 500);
  EXPECT_LT(long_robot.output.size(), 1000u);

  const Outcome escape = evoctl(evod_, "submit --preset sphere --name \"$(printf 'a\\033[2Jb')\"");
  EXPECT_EQ(escape.exit_code, client::kExitUsage) << escape.output;
  EXPECT_NE(escape.output.find("name = \"a\\x1b[2Jb\" has a control character at byte 1"), std::string::npos)
      << escape.output;
  EXPECT_EQ(escape.output.find('\x1b'), std::string::npos) << escape.output;
  const Outcome label = evoctl(evod_, "submit --preset sphere --label \"team=$(printf 'a\\nb')\"");
  EXPECT_EQ(label.exit_code, client::kExitUsage) << label.output;
  EXPECT_NE(label.output.find("labels[\"team\"] = \"a\\nb\" has a control character"), std::string::npos)
      << label.output;
}

}  // namespace
}  // namespace evo
