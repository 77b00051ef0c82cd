// The parts of evoctl that need no server: job files, presets and flags, the status table,
// the history CSV, the progress line and the check of a downloaded champion.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "evo/job_spec.hpp"
#include "evo/progress.hpp"
#include "evo/sha256.hpp"
#include "evo/spec_flags.hpp"
#include "evo_client.hpp"
#include "format.hpp"
#include "temp_dir.hpp"

namespace evo::client {
namespace {

using evo::testing::TempDir;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, sep);) parts.push_back(part);
  return parts;
}

// --- job files ---

TEST(JobFile, AGoodFileSetsExactlyTheFieldsItNames) {
  const auto spec = parse_job_json(R"({
    "name": "walker", "labels": {"team": "legs"}, "task": "walk",
    "walk": {"robot": "quadruped", "hidden": 8, "seconds": 2.5},
    "es": {"population": 30, "mutationRate": 0.05},
    "budget": {"generations": "20"}, "seed": "7", "backend": "cpu"})");
  ASSERT_TRUE(spec) << spec.status().message();
  EXPECT_EQ(spec->name(), "walker");
  EXPECT_EQ(spec->labels().at("team"), "legs");
  EXPECT_EQ(spec->task(), "walk");
  EXPECT_EQ(spec->walk().robot(), "quadruped");
  EXPECT_EQ(spec->walk().hidden(), 8);
  EXPECT_EQ(spec->walk().seconds(), 2.5f);
  EXPECT_EQ(spec->es().population(), 30);
  EXPECT_EQ(spec->es().mutation_rate(), 0.05f);  // lowerCamelCase names are accepted too
  EXPECT_EQ(spec->budget().generations(), 20);
  EXPECT_EQ(spec->seed(), 7u);
  EXPECT_EQ(spec->backend(), "cpu");
  // what the file does not name stays unset, so that the server applies its default
  EXPECT_FALSE(spec->has_dimensions());
  EXPECT_FALSE(spec->walk().has_control_every());
  EXPECT_FALSE(spec->es().has_offspring());
  EXPECT_FALSE(spec->es().has_crossover_rate());
  EXPECT_FALSE(spec->budget().has_target_fitness());
  EXPECT_FALSE(spec->has_threads());
}

TEST(JobFile, AnUnknownFieldIsAnErrorThatNamesIt) {
  const auto top = parse_job_json(R"({"task": "sphere", "popuation": 30})");
  ASSERT_FALSE(top);
  EXPECT_EQ(top.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(top.status().message().find("popuation"), std::string::npos) << top.status().message();
  const auto nested = parse_job_json(R"({"es": {"mutaton_rate": 0.1}})");
  ASSERT_FALSE(nested);
  EXPECT_NE(nested.status().message().find("mutaton_rate"), std::string::npos) << nested.status().message();
  EXPECT_EQ(exit_code(nested.status()), kExitUsage);
}

TEST(JobFile, ARobotPathIsReadIntoRobotFileRelativeToTheJobFile) {
  const TempDir dir;
  const std::string robot_text(*builtin_robot_text("quadruped"));
  dir.write("robots/mine.robot", robot_text);
  const std::string job = dir.write("job.json", R"({"task": "walk", "walk": {"robot": "robots/mine.robot"}})");
  const auto spec = load_job_file(job);
  ASSERT_TRUE(spec) << spec.status().message();
  EXPECT_EQ(spec->walk().robot_file(), robot_text);
  EXPECT_TRUE(spec->walk().robot().empty());

  // a built-in name stays a name
  const std::string builtin = dir.write("builtin.json", R"({"task": "walk", "walk": {"robot": "humanoid"}})");
  const auto named = load_job_file(builtin);
  ASSERT_TRUE(named) << named.status().message();
  EXPECT_EQ(named->walk().robot(), "humanoid");
  EXPECT_TRUE(named->walk().robot_file().empty());

  // a robot file that is not there is an error naming the path
  const std::string missing = dir.write("missing.json", R"({"walk": {"robot": "nosuch.robot"}})");
  const auto bad = load_job_file(missing);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.status().message().find("nosuch.robot"), std::string::npos) << bad.status().message();
  EXPECT_EQ(exit_code(bad.status()), kExitError);
}

TEST(JobFile, AByteOrderMarkIsSkipped) {
  const auto spec = parse_job_json("\xef\xbb\xbf{\"task\": \"sphere\", \"dimensions\": 3}");
  ASSERT_TRUE(spec) << spec.status().message();
  EXPECT_EQ(spec->task(), "sphere");
  EXPECT_EQ(spec->dimensions(), 3);
}

// protobuf's JSON parser would let the last of two equal keys win without a word
TEST(JobFile, AKeyGivenTwiceIsAnErrorThatNamesIt) {
  const auto top = parse_job_json(R"({"seed": 1, "task": "sphere", "seed": 2})");
  ASSERT_FALSE(top);
  EXPECT_EQ(top.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(top.status().message().find("key \"seed\" is given twice"), std::string::npos) << top.status().message();
  const auto inner = parse_job_json(R"({"labels": {"seed": "x"}, "walk": {"hidden": 8, "hidden": 9}, "seed": 3})");
  ASSERT_FALSE(inner);
  EXPECT_NE(inner.status().message().find("key \"walk.hidden\" is given twice"), std::string::npos)
      << inner.status().message();
  // a field without presence, where protobuf's parser let the last one win
  const auto task = parse_job_json(R"({"task": "sphere", "task": "rastrigin"})");
  ASSERT_FALSE(task);
  EXPECT_NE(task.status().message().find("key \"task\" is given twice"), std::string::npos) << task.status().message();
  // equal keys in different objects are no duplicate
  EXPECT_TRUE(parse_job_json(R"({"labels": {"seed": "x"}, "seed": 3})"));
}

TEST(JobFile, AMissingJobFileIsALocalErrorNamingIt) {
  const auto spec = load_job_file("/nonexistent/job.json");
  ASSERT_FALSE(spec);
  EXPECT_NE(spec.status().message().find("/nonexistent/job.json"), std::string::npos);
  EXPECT_EQ(exit_code(spec.status()), kExitError);
}

// a robot or job file that is not a regular file, or too long, is refused before it is read:
// /dev/zero would be read without end and a FIFO with no writer would wait for one
TEST(JobFile, OnlyRegularFilesWithinTheLimitAreRead) {
  TempDir dir;
  const std::string fifo = dir.file("pipe.robot");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  const std::string big = dir.file("big.robot");
  std::filesystem::resize_file(dir.write("big.robot", ""), kMaxRobotFileBytes + 1);
  for (const std::string& robot : {std::string("/dev/zero"), fifo, big}) {
    const std::string job = dir.write("job.json", R"({"walk": {"robot": ")" + robot + R"("}})");
    const auto spec = load_job_file(job);
    ASSERT_FALSE(spec) << robot;
    EXPECT_EQ(spec.status().code(), StatusCode::kInvalidArgument) << robot;
    EXPECT_NE(spec.status().message().find("walk.robot"), std::string::npos) << spec.status().message();
    EXPECT_NE(spec.status().message().find(robot), std::string::npos) << spec.status().message();
  }
  EXPECT_NE(load_job_file(dir.write("fifo.json", R"({"walk": {"robot": ")" + fifo + R"("}})"))
                .status()
                .message()
                .find("is not a regular file"),
            std::string::npos);
  EXPECT_NE(load_job_file(dir.write("big.json", R"({"walk": {"robot": ")" + big + R"("}})"))
                .status()
                .message()
                .find("has 1048577 bytes: at most 1048576"),
            std::string::npos);

  // the job file itself
  for (const std::string& job : {std::string("/dev/zero"), fifo}) {
    const auto spec = load_job_file(job);
    ASSERT_FALSE(spec) << job;
    EXPECT_NE(spec.status().message().find("is not a regular file"), std::string::npos) << spec.status().message();
  }
  std::filesystem::resize_file(dir.write("huge.json", ""), kMaxJobFileBytes + 1);
  const auto huge = load_job_file(dir.file("huge.json"));
  ASSERT_FALSE(huge);
  EXPECT_NE(huge.status().message().find("at most " + std::to_string(kMaxJobFileBytes)), std::string::npos)
      << huge.status().message();
}

// --- presets and flags ---

// a preset compiled as the server compiles it
JobModel compiled_preset(std::string_view name) {
  const auto spec = preset(name);
  EXPECT_TRUE(spec) << spec.status().message();
  auto m = compile_job(*spec);
  EXPECT_TRUE(m) << m.status().message();
  return *m;
}

TEST(Presets, PaperHumanoidWalkIsThePapersWalk) {
  const JobModel m = compiled_preset("paper-humanoid-walk");
  EXPECT_EQ(m.kind, TaskKind::kWalk);
  EXPECT_EQ(m.robot->name, "humanoid");
  EXPECT_EQ(m.strategy, Strategy::kGa);
  EXPECT_EQ(m.walk.fitness, WalkFitness::kDistance);
  EXPECT_EQ(m.controller.hidden, 16);
  EXPECT_EQ(m.walk.seconds, 10.0);
  EXPECT_EQ(m.walk.control_every, 2);
  EXPECT_EQ(m.mu, 100);
  EXPECT_EQ(m.lambda, 100);
  EXPECT_EQ(m.spec.es().crossover_rate(), 0.7f);
  EXPECT_EQ(m.spec.es().mutation_rate(), 0.01f);
  EXPECT_EQ(m.walk.actuation, Actuation::kVelocity);
  EXPECT_FALSE(m.walk.normalize_observations);
  EXPECT_EQ(m.walk.clock_hz, 0.0);
  EXPECT_EQ(m.walk.action_smoothing, 1.0);
  EXPECT_EQ(m.generations, 100);
  EXPECT_EQ(m.seed, 1u);
  EXPECT_EQ(spec_summary(*preset("paper-humanoid-walk"), 0), "walk, humanoid, 16 hidden, 100 x 100 generations");
}

// The walking recipes: a distribution strategy on the walking fitness, with position actuation, normalised inputs,
// a clock, smoothed actions, perturbed starts and a centre near zero (a controller that holds the initial pose).
TEST(Presets, WalkingPresetsRunTheWalkingRecipe) {
  for (const char* name : {"humanoid-walk", "humanoid-goal", "quadruped-walk"}) {
    SCOPED_TRACE(name);
    const JobModel m = compiled_preset(name);
    EXPECT_TRUE(is_robot_task(m.kind));
    EXPECT_EQ(m.strategy, Strategy::kOpenAiEs);
    EXPECT_EQ(m.walk.fitness, WalkFitness::kWalking);
    EXPECT_EQ(m.walk.actuation, Actuation::kPosition);
    EXPECT_TRUE(m.walk.normalize_observations);
    EXPECT_GT(m.walk.clock_hz, 0.0);
    EXPECT_LT(m.walk.action_smoothing, 1.0);
    EXPECT_GT(m.walk.start_noise.joint_angle, 0.0);
    EXPECT_EQ(m.spec.init(), "normal");
    EXPECT_LE(m.init_sigma, 0.05f);
  }
  EXPECT_EQ(compiled_preset("humanoid-walk").robot->name, "humanoid");
  EXPECT_EQ(compiled_preset("humanoid-goal").kind, TaskKind::kGoal);
  EXPECT_EQ(compiled_preset("quadruped-walk").robot->name, "quadruped");
}

// Each preset is its job file under client/presets, as a user would submit it, and every file there is a preset.
TEST(Presets, EachPresetIsItsJobFile) {
  ASSERT_FALSE(preset_names().empty());
  const std::vector<std::string> names = preset_names();
  for (const auto& e : std::filesystem::directory_iterator(EVO_PRESETS_DIR)) {
    EXPECT_NE(std::find(names.begin(), names.end(), e.path().stem().string()), names.end())
        << e.path() << " is not compiled in: add it to EVO_PRESETS in client/CMakeLists.txt";
  }
  for (const std::string& name : preset_names()) {
    const auto from_file = load_job_file(std::string(EVO_PRESETS_DIR) + "/" + name + ".json");
    ASSERT_TRUE(from_file) << from_file.status().message();
    const auto named = preset(name);
    ASSERT_TRUE(named) << named.status().message();
    EXPECT_EQ(named->SerializeAsString(), from_file->SerializeAsString()) << name;
    EXPECT_EQ(named->name(), name);
  }
}

TEST(Presets, SphereIs30DimensionsFor200Generations) {
  const JobModel m = compiled_preset("sphere");
  EXPECT_EQ(m.kind, TaskKind::kAnalytic);
  EXPECT_EQ(m.length, 30);
  EXPECT_EQ(m.generations, 200);
  EXPECT_EQ(m.mu, 100);
}

TEST(Presets, HumanoidGoalIsTheGoalTaskWithThreeTrials) {
  const JobModel m = compiled_preset("humanoid-goal");
  EXPECT_EQ(m.kind, TaskKind::kGoal);
  EXPECT_EQ(m.robot->name, "humanoid");
  EXPECT_EQ(m.destinations.size(), 3u);
  EXPECT_EQ(m.spec.goal().min_distance(), 2.0f);
  EXPECT_EQ(spec_summary(*preset("humanoid-goal"), 0), "goal, humanoid, 16 hidden, 128 x 300 generations");
}

TEST(Presets, AnUnknownPresetListsTheKnownOnes) {
  const auto spec = preset("nosuch");
  ASSERT_FALSE(spec);
  EXPECT_EQ(exit_code(spec.status()), kExitUsage);
  for (const auto& name : preset_names())
    EXPECT_NE(spec.status().message().find(name), std::string::npos) << spec.status().message();
}

// The spec that `evoctl submit [JOB_FILE] [--preset P] FLAGS` sends, the flags parsed as evoctl parses them.
Expected<v1::JobSpec> submitted(const std::string& job_file, const std::string& preset_name, const std::string& flags) {
  CLI::App app;
  SpecFlags spec_flags;
  spec_flags.add_to(app);
  try {
    app.parse(flags, false);
  } catch (const CLI::ParseError& e) {
    return invalid_argument(e.what());
  }
  return build_job_spec(job_file, preset_name, spec_flags);
}

TEST(Flags, AFlagOverridesAPresetFieldAndLeavesTheOthers) {
  const auto spec = submitted("", "humanoid-goal", "--population 50 --generations 3 --label team=legs --label run=a=b");
  ASSERT_TRUE(spec) << spec.status().message();
  EXPECT_EQ(spec->es().population(), 50);
  EXPECT_EQ(spec->budget().generations(), 3);
  EXPECT_EQ(spec->goal().trials(), 3);  // from the preset
  EXPECT_EQ(spec->labels().at("team"), "legs");
  EXPECT_EQ(spec->labels().at("run"), "a=b");  // split at the first '='
}

// The --task and --strategy of a job that reads the field (unread_field), to give before its flag: none where
// the default job reads it.
std::string flags_of_a_job_that_reads(const SpecField& f) {
  if (!unread_field(v1::JobSpec(), f.path)) return "";
  for (const char* task : {"sphere", "goal"}) {
    for (const char* strategy : {"ga", "openai-es", "pgpe"}) {
      v1::JobSpec s;
      s.set_task(task);
      s.mutable_es()->set_strategy(strategy);
      if (!unread_field(s, f.path)) return std::string("--task ") + task + " --strategy " + strategy + " ";
    }
  }
  ADD_FAILURE() << "no job reads " << f.path;
  return "";
}

TEST(Flags, EveryRuledFieldWithAFlagSetsItsField) {
  for (const SpecField& f : spec_fields()) {
    if (f.rule->flag().empty()) continue;
    // a value within the field's rule: a choice, or a number inside its bounds
    std::string value = "1";
    if (f.rule->choices_size() > 0)
      value = f.rule->choices(f.rule->choices_size() - 1);
    else if (f.field->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_STRING)
      value = "text";
    else if (f.field->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_BOOL)
      value = "true";
    else if (f.rule->has_max() && f.rule->max() < 1)
      value = "0.01";
    const auto spec = submitted("", "", flags_of_a_job_that_reads(f) + "--" + f.rule->flag() + " " + value);
    ASSERT_TRUE(spec) << f.path << ": " << spec.status().message();
    EXPECT_TRUE(is_set(*spec, f)) << f.path;
    EXPECT_EQ(value_text(*spec, f),
              f.field->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_STRING ? "\"" + value + "\"" : value)
        << f.path;
  }
}

TEST(Flags, UnsetFlagsLeaveFieldsUnset) {
  const auto spec = submitted("", "", "--mutation-sigma 0.25");
  ASSERT_TRUE(spec) << spec.status().message();
  EXPECT_TRUE(spec->es().has_mutation_sigma());
  EXPECT_EQ(spec->es().mutation_sigma(), 0.25f);
  for (const SpecField& f : spec_fields()) {
    if (f.path != "es.mutation_sigma") {
      EXPECT_FALSE(is_set(*spec, f)) << f.path;
    }
  }
  // a zero that the user gives is set, not "unset"
  const auto z = submitted("", "", "--offspring 0 --threads 0");
  ASSERT_TRUE(z) << z.status().message();
  EXPECT_TRUE(z->es().has_offspring());
  EXPECT_TRUE(z->has_threads());
}

TEST(Flags, AValueNotOfTheFieldsTypeIsRefusedNamingTheFlag) {
  const auto spec = submitted("", "", "--population lots");
  ASSERT_FALSE(spec);
  EXPECT_EQ(exit_code(spec.status()), kExitUsage);
  EXPECT_EQ(spec.status().message(), "--population = \"lots\" is not an integer");
  const auto sigma = submitted("", "", "--mutation-sigma 0.1x");
  ASSERT_FALSE(sigma);
  EXPECT_EQ(sigma.status().message(), "--mutation-sigma = \"0.1x\" is not a number");
}

TEST(Flags, TheHelpShowsEachFieldsDefaultAndLimit) {
  CLI::App app;
  SpecFlags flags;
  flags.add_to(app);
  const std::string help = app.help();
  EXPECT_NE(help.find("--population INT"), std::string::npos) << help;
  EXPECT_NE(help.find("ga: mu, parents kept each generation; openai-es, pgpe: samples each generation (even). Default 100; in [2, 16777216]"), std::string::npos) << help;
  EXPECT_NE(help.find("--shaping {minmax,rank}"), std::string::npos) << help;
  EXPECT_NE(help.find("--normalize-observations {true,false}"), std::string::npos) << help;
  EXPECT_NE(help.find("simulated seconds per episode. Default 10; in (0, 3600] s"), std::string::npos) << help;
  EXPECT_NE(help.find("upper gene bound (unset: the task's box). Finite and in [-1e18, 1e18]"), std::string::npos)
      << help;
}

TEST(Flags, TheRobotFlagReadsAPathAndReplacesTheOtherField) {
  const TempDir dir;
  const std::string robot_text(*builtin_robot_text("quadruped"));
  const std::string robot = dir.write("crab.robot", robot_text);
  const auto from_file = submitted("", "humanoid-walk", "--robot " + robot);
  ASSERT_TRUE(from_file) << from_file.status().message();
  EXPECT_EQ(from_file->walk().robot_file(), robot_text);
  EXPECT_FALSE(from_file->walk().has_robot());

  // a job file's robot file, overridden by a built-in name
  const std::string job = dir.write("job.json", R"({"task": "walk", "walk": {"robot": "crab.robot"}})");
  const auto named = submitted(job, "", "--robot quadruped");
  ASSERT_TRUE(named) << named.status().message();
  EXPECT_EQ(named->walk().robot(), "quadruped");
  EXPECT_FALSE(named->walk().has_robot_file());
}

TEST(Flags, ARobotFileErrorNamesTheFileAndItsLine) {
  const TempDir dir;
  // line 3 is a body without its shape
  const std::string text = "robot broken\nbody torso box 0.2 0.2 0.2 mass 1 at 0 0 1\nbody leg\n";
  const std::string robot = dir.write("robots/broken.robot", text);
  const auto flag = submitted("", "", "--task walk --robot " + robot);
  ASSERT_FALSE(flag);
  EXPECT_EQ(exit_code(flag.status()), kExitUsage);
  EXPECT_EQ(flag.status().message().rfind(robot + ":3: ", 0), 0u) << flag.status().message();
  EXPECT_EQ(flag.status().message().find("walk.robot_file"), std::string::npos) << flag.status().message();
  // in a job file, the path it gives, against its directory
  const std::string job = dir.write("job.json", R"({"task": "walk", "walk": {"robot": "robots/broken.robot"}})");
  const auto file = submitted(job, "", "");
  ASSERT_FALSE(file);
  EXPECT_EQ(exit_code(file.status()), kExitUsage);
  EXPECT_NE(file.status().message().find("job file " + job + ": walk.robot: " + robot + ":3: "), std::string::npos)
      << file.status().message();
}

// A flag that the job would not read is refused before anything is read or sent, naming the flag, its field,
// the jobs that read it and the job's own task or strategy.
TEST(Flags, AFlagTheJobWouldNotReadIsRefusedNamingItAndWhy) {
  const std::pair<std::string, std::string> cases[] = {
      // the robot file is not read: it does not exist
      {"--task sphere --robot nowhere/biped.robot",
       "--robot sets walk.robot_file, which applies to task \"walk\" or \"goal\" only, and this job's is \"sphere\""},
      {"--robot quadruped",
       "--robot sets walk.robot, which applies to task \"walk\" or \"goal\" only, and this job's is \"sphere\" (the "
       "default)"},
      {"--hidden 8 --generations 5",
       "--hidden sets walk.hidden, which applies to task \"walk\" or \"goal\" only, and this job's is \"sphere\" "
       "(the default)"},
      {"--task rastrigin --dt 0.01",
       "--dt sets physics.dt, which applies to task \"walk\" or \"goal\" only, and this job's is \"rastrigin\""},
      {"--task walk --goal-trials 3",
       "--goal-trials sets goal.trials, which applies to task \"goal\" only, and this job's is \"walk\""},
      {"--task goal --dimensions 10",
       "--dimensions sets dimensions, which applies to task \"sphere\", \"rastrigin\", \"rosenbrock\" or \"ackley\" "
       "only, and this job's is \"goal\""},
      {"--openai-sigma 0.1",
       "--openai-sigma sets es.openai.sigma, which applies to es.strategy \"openai-es\" only, and this job's is \"ga\" "
       "(the default)"},
      {"--strategy pgpe --mutation-rate 0.1",
       "--mutation-rate sets es.mutation_rate, which applies to es.strategy \"ga\" only, and this job's is \"pgpe\""},
      {"--strategy openai-es --pgpe-momentum 0.5",
       "--pgpe-momentum sets es.pgpe.momentum, which applies to es.strategy \"pgpe\" only, and this job's is "
       "\"openai-es\""},
  };
  for (const auto& [flags, said] : cases) {
    const auto spec = submitted("", "", flags);
    ASSERT_FALSE(spec) << flags;
    EXPECT_EQ(exit_code(spec.status()), kExitUsage) << flags;
    EXPECT_EQ(spec.status().message(), said) << flags;
  }
  // the same flags where the job reads them
  const auto read = submitted("", "",
                              "--task goal --robot quadruped --hidden 8 --dt 0.01 --goal-trials 3 --strategy pgpe "
                              "--pgpe-momentum 0.5");
  ASSERT_TRUE(read) << read.status().message();
  EXPECT_TRUE(compile_job(*read)) << compile_job(*read).status().message();
}

// A flag that changes the task or the strategy of a preset or a job file is refused, naming the flag and the
// preset or file, where a field that they set would go unread; where every field is still read, it is taken.
TEST(Flags, ATaskOrStrategyThatLeavesAFieldOfThePresetUnreadIsRefusedNamingBoth) {
  const auto task = submitted("", "humanoid-walk", "--task sphere");
  ASSERT_FALSE(task);
  EXPECT_EQ(exit_code(task.status()), kExitUsage);
  EXPECT_EQ(task.status().message().rfind("--task sphere does not fit the preset humanoid-walk, whose walk.", 0), 0u)
      << task.status().message();
  EXPECT_NE(task.status().message().find("applies to task \"walk\" or \"goal\" only, and this job's is \"sphere\""),
            std::string::npos)
      << task.status().message();
  const auto strategy = submitted("", "humanoid-walk", "--strategy ga");
  ASSERT_FALSE(strategy);
  EXPECT_EQ(
      strategy.status().message().rfind("--strategy ga does not fit the preset humanoid-walk, whose es.openai.", 0), 0u)
      << strategy.status().message();

  // a job file that sets a part its own task does not read
  const TempDir dir;
  const std::string job = dir.write("job.json", R"({"task": "sphere", "walk": {"hidden": 8}})");
  const auto file = submitted(job, "", "--generations 5");
  ASSERT_FALSE(file);
  EXPECT_EQ(file.status().message(), "job file " + job +
                                         ": walk.hidden = 8 applies to task \"walk\" or \"goal\" only, and this "
                                         "job's is \"sphere\"");

  // every field still read: another analytic task, the walk task on the sphere preset, the goal task on a walk
  for (const auto& [preset_name, flags] : {std::pair{"sphere", "--task rastrigin"}, std::pair{"sphere", "--task walk"},
                                           std::pair{"humanoid-walk", "--task goal"}}) {
    const auto spec = submitted("", preset_name, flags);
    ASSERT_TRUE(spec) << preset_name << " " << flags << ": " << spec.status().message();
    EXPECT_TRUE(compile_job(*spec)) << preset_name << " " << flags << ": " << compile_job(*spec).status().message();
  }
}

TEST(Flags, AJobFileAndAPresetTogetherAreAUsageError) {
  const TempDir dir;
  const std::string job = dir.write("job.json", R"({"task": "sphere"})");
  const auto spec = submitted(job, "sphere", "");
  ASSERT_FALSE(spec);
  EXPECT_EQ(exit_code(spec.status()), kExitUsage);
}

TEST(Flags, LabelsAreKeyEqualsValue) {
  const auto ok = parse_label("k=v");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->first, "k");
  EXPECT_EQ(ok->second, "v");
  const auto empty_value = parse_label("k=");
  ASSERT_TRUE(empty_value);
  EXPECT_EQ(empty_value->second, "");
  EXPECT_FALSE(parse_label("novalue"));
  EXPECT_FALSE(parse_label("=v"));
  const auto spec = submitted("", "", "--label broken");
  ASSERT_FALSE(spec);
  EXPECT_NE(spec.status().message().find("broken"), std::string::npos);
}

// --- errors and exit codes ---

TEST(ExitCodes, OneTableMapsEveryStatus) {
  const std::vector<std::pair<grpc::StatusCode, int>> table = {
      {grpc::StatusCode::OK, 0},
      {grpc::StatusCode::INVALID_ARGUMENT, 2},
      {grpc::StatusCode::OUT_OF_RANGE, 2},
      {grpc::StatusCode::NOT_FOUND, 3},
      {grpc::StatusCode::FAILED_PRECONDITION, 4},
      {grpc::StatusCode::UNAVAILABLE, 5},
      {grpc::StatusCode::DEADLINE_EXCEEDED, 5},
      {grpc::StatusCode::RESOURCE_EXHAUSTED, 6},
      {grpc::StatusCode::INTERNAL, 1},
      {grpc::StatusCode::UNKNOWN, 1},
      {grpc::StatusCode::CANCELLED, 1},
      {grpc::StatusCode::PERMISSION_DENIED, 1},
      {grpc::StatusCode::DATA_LOSS, 1},
      {grpc::StatusCode::UNIMPLEMENTED, 1},
  };
  for (const auto& [code, exit] : table) {
    EXPECT_EQ(exit_code(grpc::Status(code, "x")), exit) << status_code_name(code);
    EXPECT_EQ(classify(code).exit_code, exit) << status_code_name(code);
  }
  EXPECT_EQ(exit_code(Status::ok()), 0);
  EXPECT_EQ(exit_code(invalid_argument("x")), 2);
  EXPECT_EQ(exit_code(unavailable("disk")), 1);  // a local error is never "server unreachable"
}

TEST(ExitCodes, MessagesNameTheCodeTheServerMessageAndWhatToDo) {
  const std::string not_found = error_text(grpc::Status(grpc::StatusCode::NOT_FOUND, "no job job-000009"), "h:1");
  EXPECT_EQ(not_found.rfind("evoctl: NOT_FOUND: no job job-000009\n", 0), 0u) << not_found;
  EXPECT_NE(not_found.find("evoctl list"), std::string::npos) << not_found;

  const std::string down =
      error_text(grpc::Status(grpc::StatusCode::UNAVAILABLE, "failed to connect"), "10.0.0.2:7433");
  EXPECT_EQ(down.rfind("evoctl: UNAVAILABLE: failed to connect\n", 0), 0u) << down;
  EXPECT_NE(down.find("10.0.0.2:7433"), std::string::npos) << down;
  EXPECT_NE(down.find("is evod running? start it with `evod` or set --server / EVO_SERVER"), std::string::npos) << down;

  // a code without an obvious next step prints one line; a caller's hint replaces the table's
  EXPECT_EQ(error_text(grpc::Status(grpc::StatusCode::INTERNAL, "boom"), "h:1"), "evoctl: INTERNAL: boom");
  EXPECT_EQ(error_text(grpc::Status(grpc::StatusCode::NOT_FOUND, "none"), "h:1", "do this"),
            "evoctl: NOT_FOUND: none\nevoctl: do this");
}

TEST(ServerAddress, FlagOverridesEnvironmentOverridesDefault) {
  ::unsetenv("EVO_SERVER");
  EXPECT_EQ(server_address(""), "127.0.0.1:7433");
  ::setenv("EVO_SERVER", "gpu-box:9000", 1);
  EXPECT_EQ(server_address(""), "gpu-box:9000");
  EXPECT_EQ(server_address("other:1"), "other:1");
  ::unsetenv("EVO_SERVER");
}

// --- states ---

TEST(States, ShortNamesRoundTrip) {
  for (const auto state : {v1::JOB_STATE_QUEUED, v1::JOB_STATE_RUNNING, v1::JOB_STATE_PAUSED, v1::JOB_STATE_SUCCEEDED,
                           v1::JOB_STATE_FAILED, v1::JOB_STATE_CANCELLED}) {
    const auto parsed = parse_state(state_name(state));
    ASSERT_TRUE(parsed) << state_name(state);
    EXPECT_EQ(*parsed, state);
  }
  EXPECT_EQ(state_name(v1::JOB_STATE_RUNNING), "running");
  EXPECT_EQ(*parse_state("JOB_STATE_PAUSED"), v1::JOB_STATE_PAUSED);
  EXPECT_EQ(*parse_state("Succeeded"), v1::JOB_STATE_SUCCEEDED);
  EXPECT_FALSE(parse_state("unspecified"));
  EXPECT_FALSE(parse_state("done"));
  EXPECT_TRUE(is_final(v1::JOB_STATE_CANCELLED));
  EXPECT_FALSE(is_final(v1::JOB_STATE_PAUSED));
}

TEST(States, WatchNamesAResumeAndStaysQuietWhenNothingChanged) {
  v1::Job job;
  job.set_id("job-000001");
  job.set_state(v1::JOB_STATE_RUNNING);
  EXPECT_EQ(state_change_text(job, std::nullopt), "job-000001 running");
  EXPECT_EQ(state_change_text(job, v1::JOB_STATE_RUNNING), "");
  EXPECT_EQ(state_change_text(job, v1::JOB_STATE_PAUSED), "job-000001 resumed");
  job.set_state(v1::JOB_STATE_QUEUED);
  job.set_message("waiting for a run slot");
  EXPECT_EQ(state_change_text(job, v1::JOB_STATE_RUNNING), "job-000001 queued: waiting for a run slot");
}

// --- history ---

TEST(History, CsvHasAHeaderOfFieldNamesAndEveryFieldInARow) {
  const std::string header = history_csv_header();
  EXPECT_EQ(header,
            "generation,evaluations,max,min,mean,std,finite,best_ever,best_ever_generation,elapsed_seconds,"
            "es_seconds,evaluation_seconds,physics_seconds,controller_seconds,episodes,falls,"
            "blow_ups,physics_steps,center_fitness");
  v1::GenerationReport r;
  r.set_generation(12);
  r.set_evaluations(1300);
  r.set_max(0.1f);
  r.set_min(std::numeric_limits<float>::quiet_NaN());
  r.set_mean(-1.0 / 3.0);
  r.set_std(0.25);
  r.set_finite(99);
  r.set_best_ever(1.5f);
  r.set_best_ever_generation(11);
  r.set_elapsed_seconds(2.0);
  r.set_es_seconds(1e-5);
  r.set_evaluation_seconds(0.125);
  r.set_physics_seconds(0.1);
  r.set_controller_seconds(0);
  r.set_episodes(100);
  r.set_falls(7);
  r.set_blow_ups(1);
  r.set_physics_steps(123456789012LL);
  r.set_center_fitness(-2.5f);
  const std::string row = history_csv_row(r);
  EXPECT_EQ(row, "12,1300,0.1,nan,-0.3333333333333333,0.25,99,1.5,11,2,1e-05,0.125,0.1,0,100,7,1,123456789012,-2.5");
  const auto cells = split(row, ',');
  ASSERT_EQ(cells.size(), split(header, ',').size());
  // floating-point cells read back to the same bits
  const float max = std::strtof(cells[2].c_str(), nullptr);
  const float recorded = r.max();
  EXPECT_EQ(std::memcmp(&max, &recorded, sizeof max), 0);
  EXPECT_EQ(std::strtod(cells[4].c_str(), nullptr), r.mean());
}

TEST(History, TableRowsLineUpWithTheHeader) {
  v1::GenerationReport r;
  r.set_generation(3);
  r.set_best_ever(2.5f);
  r.set_evaluations(400);
  const std::string header = history_table_header();
  const std::string row = history_table_row(r);
  EXPECT_EQ(row.size(), header.size());
  // each value ends where its column's name ends (right-aligned columns)
  const auto column_end = [&](const std::string& name) { return header.find(name) + name.size(); };
  EXPECT_EQ(row.substr(column_end("generation") - 1, 1), "3") << row;
  EXPECT_EQ(row.substr(column_end("evaluations") - 3, 3), "400") << row;
  EXPECT_EQ(row.substr(column_end("best_ever") - 3, 3), "2.5") << row;
  EXPECT_EQ(row.substr(column_end("falls") - 1, 1), "-") << row;  // no episodes: an analytic task
  // a robot task's falls, of its episodes
  r.set_episodes(129);
  r.set_falls(7);
  const std::string walk = history_table_row(r);
  EXPECT_EQ(walk.size(), header.size());
  EXPECT_EQ(walk.substr(column_end("falls") - 5, 5), "7/129") << walk;
}

// reports of generations first..last, each with its generation and its evaluations
v1::GetHistoryResponse reports(int first, int last) {
  v1::GetHistoryResponse h;
  for (int g = first; g <= last; ++g) {
    v1::GenerationReport& r = *h.add_reports();
    r.set_generation(g);
    r.set_evaluations(100 * (g + 1));
  }
  return h;
}

TEST(History, SeveralJobsShareOneHeaderAndEachRowStartsWithItsJob) {
  const std::vector<JobHistory> jobs = {{"job-000001", reports(0, 1)}, {"job-000012", reports(5, 5)}};
  const auto csv = split(history_text(jobs, true), '\n');
  ASSERT_EQ(csv.size(), 4u);
  EXPECT_EQ(csv[0], "job," + history_csv_header());
  const std::vector<std::pair<std::string, std::string>> rows = {
      {"job-000001", "0,100,"}, {"job-000001", "1,200,"}, {"job-000012", "5,600,"}};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(csv[i + 1].rfind(rows[i].first + "," + rows[i].second, 0), 0u) << csv[i + 1];
    EXPECT_EQ(split(csv[i + 1], ',').size(), split(csv[0], ',').size()) << csv[i + 1];
  }
  // the table: the job column first, every row as long as the header
  const auto table = split(history_text(jobs, false), '\n');
  ASSERT_EQ(table.size(), 4u);
  EXPECT_EQ(table[0].rfind("job ", 0), 0u) << table[0];
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(table[i + 1].rfind(rows[i].first + " ", 0), 0u) << table[i + 1];
    EXPECT_EQ(table[i + 1].size(), table[0].size()) << table[i + 1];
  }
  // one job: no job column, as before
  const auto one = split(history_text({jobs[0]}, true), '\n');
  ASSERT_EQ(one.size(), 3u);
  EXPECT_EQ(one[0], history_csv_header());
  EXPECT_EQ(one[1].rfind("0,100,", 0), 0u) << one[1];
}

// --- compare ---

// the cells of the table row that starts with `name` (cells are two or more spaces apart), or none
std::vector<std::string> row_of(const std::string& table, const std::string& name) {
  for (const std::string& line : split(table, '\n')) {
    if (line.rfind(name + "  ", 0) != 0) continue;
    std::vector<std::string> cells;
    for (std::size_t at = 0; at < line.size();) {
      const std::size_t end = line.find("  ", at);
      cells.push_back(line.substr(at, end - at));
      if (end == std::string::npos) break;
      at = line.find_first_not_of(' ', end);
    }
    return cells;
  }
  return {};
}

TEST(Compare, TheFieldsThatDifferAndTheResultsSideBySide) {
  JobResult sphere;
  sphere.job.set_id("job-000001");
  sphere.job.mutable_spec()->set_task("sphere");
  sphere.job.mutable_spec()->set_dimensions(30);
  sphere.job.mutable_spec()->set_seed(1);
  sphere.job.mutable_spec()->mutable_es()->set_population(100);
  (*sphere.job.mutable_spec()->mutable_labels())["team"] = "a";
  sphere.job.set_state(v1::JOB_STATE_SUCCEEDED);
  sphere.job.set_generation(200);
  sphere.job.set_generations_budget(200);
  sphere.job.set_best_fitness(-4.08583f);
  sphere.job.set_best_generation(198);
  sphere.job.set_evaluations(20100);
  sphere.job.set_running_seconds(75);
  JobResult other = sphere;
  other.job.set_id("job-000002");
  other.job.mutable_spec()->mutable_es()->set_population(50);
  (*other.job.mutable_spec()->mutable_labels())["team"] = "b";
  other.job.set_state(v1::JOB_STATE_RUNNING);
  other.job.set_generation(57);
  other.job.set_best_fitness(std::numeric_limits<double>::quiet_NaN());

  const std::string text = compare_text({sphere, other});
  using Cells = std::vector<std::string>;
  EXPECT_EQ(row_of(text, "FIELD"), (Cells{"FIELD", "job-000001", "job-000002"})) << text;
  EXPECT_EQ(row_of(text, "es.population"), (Cells{"es.population", "100", "50"})) << text;
  EXPECT_EQ(row_of(text, "labels"), (Cells{"labels", "team=a", "team=b"})) << text;
  for (const std::string same : {"task", "dimensions", "seed", "walk.hidden"}) {
    EXPECT_TRUE(row_of(text, same).empty()) << same << ": " << text;
  }
  EXPECT_EQ(row_of(text, "state"), (Cells{"state", "succeeded", "running"})) << text;
  EXPECT_EQ(row_of(text, "generation"), (Cells{"generation", "200/200", "57/200"})) << text;
  EXPECT_EQ(row_of(text, "best fitness"), (Cells{"best fitness", "-4.08583", "-"})) << text;
  EXPECT_EQ(row_of(text, "best generation"), (Cells{"best generation", "198", "-"})) << text;
  EXPECT_EQ(row_of(text, "evaluations"), (Cells{"evaluations", "20100", "20100"})) << text;
  EXPECT_EQ(row_of(text, "running time"), (Cells{"running time", "1m15s", "1m15s"})) << text;
  EXPECT_TRUE(row_of(text, "falls (last generation)").empty()) << text;  // no robot job

  // a robot job: its walk fields against the sphere's unset ones, two robot files apart, its last falls
  JobResult walker = other;
  walker.job.set_id("job-000003");
  walker.job.mutable_spec()->set_task("walk");
  walker.job.mutable_spec()->clear_dimensions();
  walker.job.mutable_spec()->mutable_walk()->set_hidden(16);
  walker.job.mutable_spec()->mutable_walk()->set_robot_file("robot a\n");
  JobResult twin = walker;
  twin.job.set_id("job-000004");
  twin.job.mutable_spec()->mutable_walk()->set_robot_file("robot b\n");
  walker.last_report.emplace().set_episodes(129);
  walker.last_report->set_falls(7);
  const std::string robots = compare_text({sphere, walker, twin});
  EXPECT_EQ(row_of(robots, "walk.hidden"), (Cells{"walk.hidden", "-", "16", "16"})) << robots;
  const Cells files = row_of(robots, "walk.robot_file");
  ASSERT_EQ(files.size(), 4u) << robots;
  EXPECT_EQ(files[1], "-");
  EXPECT_EQ(files[2].rfind("file, 8 B, sha256 ", 0), 0u) << files[2];
  EXPECT_NE(files[2], files[3]);
  EXPECT_EQ(row_of(robots, "falls (last generation)"), (Cells{"falls (last generation)", "-", "7/129", "-"})) << robots;

  // the same specs: no field differs
  EXPECT_EQ(compare_text({sphere, sphere}).rfind("no field of the specs differs\n", 0), 0u);
}

// --- progress ---

TEST(Progress, HalfTheBudgetShowsFiftyPercentAndItsEta) {
  const std::string line = ProgressLine::format({10, 20, 1.5, 1.25, 0.25, 0.125, 2.0});
  EXPECT_NE(line.find("gen     10/20"), std::string::npos) << line;
  EXPECT_NE(line.find("[############------------]"), std::string::npos) << line;
  EXPECT_NE(line.find(" 50%"), std::string::npos) << line;
  EXPECT_NE(line.find("best 1.5 "), std::string::npos) << line;
  EXPECT_NE(line.find("now 1.25 "), std::string::npos) << line;
  EXPECT_NE(line.find("mean 0.25 "), std::string::npos) << line;
  EXPECT_NE(line.find("std 0.125 "), std::string::npos) << line;
  EXPECT_NE(line.find("2.0 gen/s"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA 0:05"), std::string::npos) << line;  // 10 generations left at 2 per second
  // no rate yet: no ETA
  EXPECT_NE(ProgressLine::format({0, 20, NAN, NAN, NAN, NAN, 0.0}).find("ETA --:--"), std::string::npos);
  // past the budget (a job stopped by time or target) stays at 100%
  EXPECT_NE(ProgressLine::format({30, 20, 1, 1, 1, 0, 1.0}).find("100%"), std::string::npos);
}

TEST(Progress, ALineFitsItsTerminalDroppingTheLeastNeededPartsFirst) {
  const Progress p{10, 20, 1.5, 1.25, 0.25, 0.125, 2.0, 7, 129};
  const std::string whole = ProgressLine::format(p);
  EXPECT_GT(whole.size(), 79u) << whole;
  EXPECT_NE(whole.find("falls 7/129"), std::string::npos) << whole;  // a robot job's falls
  const std::string narrow = ProgressLine::format(p, 79);
  EXPECT_LE(narrow.size(), 79u) << narrow;
  for (const char* kept : {"gen     10/20", " 50%", "best 1.5", "falls 7/129", "ETA 0:05"})
    EXPECT_NE(narrow.find(kept), std::string::npos) << kept << " is not in: " << narrow;
  EXPECT_EQ(narrow.find("std "), std::string::npos) << narrow;  // the first to go
  EXPECT_LE(ProgressLine::format(p, 30).size(), 30u);
  // the last line of a job says no ETA
  EXPECT_EQ(ProgressLine::format(p, SIZE_MAX, true).find("ETA"), std::string::npos);
  // an analytic task has no falls
  EXPECT_EQ(ProgressLine::format({10, 20, 1.5, 1.25, 0.25, 0.125, 2.0}).find("falls"), std::string::npos);
}

TEST(Progress, TheRateOfAReportIsTheJobsOwn) {
  v1::GenerationReport r;
  r.set_generation(40);
  r.set_elapsed_seconds(8.0);  // a watch that attaches now still sees 5 generations per second
  r.set_best_ever(3.0f);
  r.set_max(2.0f);
  r.set_mean(1.0);
  r.set_std(0.5);
  const Progress p = progress_of(r, 100);
  EXPECT_EQ(p.generation, 40);
  EXPECT_EQ(p.budget, 100);
  EXPECT_DOUBLE_EQ(p.generations_per_second, 5.0);
  EXPECT_EQ(p.best, 3.0);
  EXPECT_EQ(p.current, 2.0);
  EXPECT_NE(ProgressLine::format(p).find("ETA 0:12"), std::string::npos);  // 60 left at 5/s
}

TEST(Progress, OffATerminalOneLineEveryNGenerationsAndTheLast) {
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  {
    ProgressLine line(out, 10);
    for (std::int64_t g = 1; g <= 25; ++g) line.update({g, 25, 1.0, 1.0, 0.5, 0.1, 5.0});
    line.note("job-000001 paused");
    line.finish({25, 25, 1.0, 1.0, 0.5, 0.1, 5.0});
    line.finish({25, 25, 1.0, 1.0, 0.5, 0.1, 5.0});  // once only
  }
  std::rewind(out);
  std::string text;
  for (int c; (c = std::fgetc(out)) != EOF;) text.push_back(static_cast<char>(c));
  std::fclose(out);
  const auto lines = split(text, '\n');
  ASSERT_EQ(lines.size(), 4u) << text;
  EXPECT_EQ(lines[0].rfind("gen     10/25", 0), 0u) << text;
  EXPECT_EQ(lines[1].rfind("gen     20/25", 0), 0u) << text;
  EXPECT_EQ(lines[2], "job-000001 paused");
  EXPECT_EQ(lines[3].rfind("gen     25/25", 0), 0u) << text;
  EXPECT_EQ(text.find('\r'), std::string::npos);  // no redraws in a log
}

// --- champion files ---

TEST(Champion, DownloadedBytesMustMatchTheHeadersSizeAndSha256) {
  const std::string bytes = "{\"format\": \"evo.champion\"}\n";
  v1::ChampionHeader h;
  h.set_total_bytes(bytes.size());
  h.set_sha256(sha256_hex(bytes));
  EXPECT_TRUE(verify_champion(h, bytes).is_ok());

  // one flipped byte
  std::string flipped = bytes;
  flipped[3] ^= 1;
  const Status bad_sha = verify_champion(h, flipped);
  ASSERT_FALSE(bad_sha.is_ok());
  EXPECT_NE(bad_sha.message().find("SHA-256"), std::string::npos) << bad_sha.message();
  EXPECT_NE(bad_sha.message().find(h.sha256()), std::string::npos) << bad_sha.message();
  EXPECT_EQ(exit_code(bad_sha), kExitError);

  // one byte short
  const Status short_file = verify_champion(h, std::string_view(bytes).substr(1));
  ASSERT_FALSE(short_file.is_ok());
  EXPECT_NE(short_file.message().find(std::to_string(bytes.size())), std::string::npos) << short_file.message();
  EXPECT_EQ(exit_code(short_file), kExitError);
}

TEST(Champion, TheLineSaysWhatWasWritten) {
  v1::ChampionHeader h;
  h.set_total_bytes(12345);
  h.set_sha256("ab12cd34ef56ab12cd34ef56ab12cd34ef56ab12cd34ef56ab12cd34ef56abcd");
  h.set_as_of_generation(20);
  h.set_bred_generation(17);
  h.set_fitness(1.234f);
  EXPECT_EQ(champion_text("job-000001", h, "out.json"),
            "champion of job-000001 as of generation 20: fitness 1.234 (bred in generation 17), 12345 bytes, "
            "sha256 ab12cd34ef56…, written to out.json");
}

// --- the job list ---

v1::Job listed_job(const std::string& id, float best, double running, std::int64_t generation) {
  v1::Job job;
  job.set_id(id);
  job.set_best_fitness(best);
  job.set_running_seconds(running);
  job.set_generation(generation);
  return job;
}

std::vector<std::string> ids_in_order(const google::protobuf::RepeatedPtrField<v1::Job>& jobs) {
  std::vector<std::string> ids;
  for (const auto& job : jobs) ids.push_back(job.id());
  return ids;
}

TEST(List, EachSortPutsItsFirstRowsFirstAndJobsWithoutAFitnessLast) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  google::protobuf::RepeatedPtrField<v1::Job> jobs;
  // a: oldest, no fitness yet; b: best, shortest; c: newest (ids count submissions), furthest; d: ties c's
  // fitness, longest
  const std::string a = "job-1", b = "job-2", c = "job-10", d = "job-9";
  *jobs.Add() = listed_job(a, nan, 0.0, -1);
  *jobs.Add() = listed_job(b, 5.0f, 1.0, 3);
  *jobs.Add() = listed_job(c, -2.0f, 2.0, 9);
  *jobs.Add() = listed_job(d, -2.0f, 8.0, 4);
  const auto sorted = [&](JobOrder order, bool reverse) {
    auto copy = jobs;
    sort_jobs(order, reverse, &copy);
    return ids_in_order(copy);
  };
  using Ids = std::vector<std::string>;
  EXPECT_EQ(sorted(JobOrder::kCreated, false), (Ids{a, b, d, c}));
  EXPECT_EQ(sorted(JobOrder::kCreated, true), (Ids{c, d, b, a}));
  EXPECT_EQ(sorted(JobOrder::kFitness, false), (Ids{b, c, d, a}));  // ties keep their order
  EXPECT_EQ(sorted(JobOrder::kFitness, true), (Ids{c, d, b, a}));   // no fitness: last either way
  EXPECT_EQ(sorted(JobOrder::kRuntime, false), (Ids{d, c, b, a}));
  EXPECT_EQ(sorted(JobOrder::kGeneration, false), (Ids{c, d, b, a}));
  EXPECT_EQ(sorted(JobOrder::kGeneration, true), (Ids{a, b, d, c}));
  for (const char* name : {"created", "fitness", "runtime", "generation"}) EXPECT_TRUE(parse_job_order(name)) << name;
  const auto bad = parse_job_order("best");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.status().message(),
            "--sort = \"best\" is not an order: must be one of created, fitness, runtime, generation");
}

TEST(List, TheTableShowsTheRobotTheArchivalAndTheLabelsCutToTheirColumn) {
  google::protobuf::RepeatedPtrField<v1::Job> jobs;
  v1::Job& walker = *jobs.Add();
  walker.set_id("job-000001");
  walker.mutable_spec()->set_task("walk");
  walker.set_robot("crab");
  walker.set_state(v1::JOB_STATE_SUCCEEDED);
  walker.set_archived(true);
  (*walker.mutable_spec()->mutable_labels())["team"] = "legs";
  (*walker.mutable_spec()->mutable_labels())["arm"] = "none";
  v1::Job& sphere = *jobs.Add();
  sphere.set_id("job-000002");
  sphere.mutable_spec()->set_task("sphere");
  sphere.set_state(v1::JOB_STATE_RUNNING);
  (*sphere.mutable_spec()->mutable_labels())["note"] = std::string(60, 'x');
  const std::vector<std::string> lines = split(jobs_table(jobs, 0.0), '\n');
  ASSERT_EQ(lines.size(), 3u);
  const auto cells = [](const std::string& line) {
    std::vector<std::string> out;
    std::stringstream in(line);
    for (std::string cell; in >> cell;) out.push_back(cell);
    return out;
  };
  // ID NAME TASK ROBOT STATE(, archived) GEN/BUDGET BEST BACKEND AGE/RUNTIME LABELS
  const std::vector<std::string> header = cells(lines[0]);
  ASSERT_EQ(header.size(), 10u);
  EXPECT_EQ(header[3], "ROBOT");
  EXPECT_EQ(header[9], "LABELS");
  const std::vector<std::string> first = cells(lines[1]);
  ASSERT_EQ(first.size(), 11u) << lines[1];  // "succeeded, archived" is two words
  EXPECT_EQ(first[3], "crab");
  EXPECT_EQ(first[4] + " " + first[5], "succeeded, archived");
  EXPECT_EQ(first[10], "arm=none,team=legs");  // sorted by key
  const std::vector<std::string> second = cells(lines[2]);
  ASSERT_EQ(second.size(), 10u) << lines[2];
  EXPECT_EQ(second[3], "-");  // an analytic task has no robot
  EXPECT_EQ(second[9].size(), kLabelsColumnWidth);
  EXPECT_EQ(second[9], "note=" + std::string(kLabelsColumnWidth - 8, 'x') + "...");
  // the columns line up: LABELS starts at the same place in every row
  EXPECT_EQ(lines[1].find("arm=none"), lines[0].find("LABELS"));
  EXPECT_EQ(lines[2].find("note="), lines[0].find("LABELS"));
}

// a name or label stored before control characters were refused is shown escaped: a NUL no longer
// ends the listing and an escape sequence no longer reaches the terminal
TEST(List, ControlCharactersInNamesAndLabelsAreShownEscaped) {
  google::protobuf::RepeatedPtrField<v1::Job> jobs;
  for (int i = 0; i < 3; ++i) {
    v1::Job& job = *jobs.Add();
    job.set_id("job-00000" + std::to_string(i + 1));
    job.mutable_spec()->set_task("sphere");
    job.set_state(v1::JOB_STATE_SUCCEEDED);
  }
  jobs[0].mutable_spec()->set_name(std::string("nul\0here", 8));
  jobs[1].mutable_spec()->set_name("clear\x1b[2J");
  (*jobs[1].mutable_spec()->mutable_labels())["note"] = "bell\a";
  const std::string table = jobs_table(jobs, 0.0);
  std::string without_newlines = table;
  std::erase(without_newlines, '\n');
  EXPECT_EQ(find_control_character(without_newlines), std::string::npos) << table;
  const std::vector<std::string> lines = split(table, '\n');
  ASSERT_EQ(lines.size(), 4u) << table;
  EXPECT_NE(lines[1].find("nul\\x00here"), std::string::npos) << lines[1];
  EXPECT_NE(lines[2].find("clear\\x1b[2J"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find("note=bell\\x07"), std::string::npos) << lines[2];
  EXPECT_NE(lines[3].find("job-000003"), std::string::npos) << lines[3];
  const std::string status = format_job(jobs[1], 0.0);
  EXPECT_EQ(status.find('\x1b'), std::string::npos) << status;
  EXPECT_NE(status.find("clear\\x1b[2J"), std::string::npos) << status;
  EXPECT_EQ(labels_text(jobs[1]).find('\a'), std::string::npos);
}

// --- JSON output ---

TEST(Status, ARobotJobSaysWhereItsControllersRunAndAnAnalyticOneDoesNot) {
  v1::Job job;
  job.set_id("job-000001");
  job.set_backend("cuda");
  job.set_device("NVIDIA H100 80GB HBM3");
  EXPECT_EQ(format_job(job, 0.0).find("controllers"), std::string::npos) << format_job(job, 0.0);
  job.set_controllers("gpu");
  const std::string text = format_job(job, 0.0);
  const std::size_t at = text.find("controllers");
  ASSERT_NE(at, std::string::npos) << text;
  EXPECT_NE(text.substr(at, text.find('\n', at) - at).find("gpu"), std::string::npos) << text;
}

TEST(Json, OutputKeepsPresenceAndTheProtosFieldNames) {
  auto spec = preset("humanoid-walk");
  ASSERT_TRUE(spec);
  spec->mutable_walk()->set_control_every(2);
  spec->mutable_es()->set_population(100);
  const std::string json = to_json(*spec);
  EXPECT_EQ(json.find('\n'), std::string::npos) << json;  // one object per line
  EXPECT_NE(json.find("\"control_every\":2"), std::string::npos) << json;
  EXPECT_NE(json.find("\"population\":100"), std::string::npos) << json;
  EXPECT_EQ(json.find("offspring"), std::string::npos) << json;  // unset optional fields stay absent
  EXPECT_EQ(json.find("dimensions"), std::string::npos) << json;
  // and it reads back as the same spec
  const auto back = parse_job_json(json);
  ASSERT_TRUE(back) << back.status().message();
  EXPECT_EQ(back->SerializeAsString(), spec->SerializeAsString());
}

}  // namespace
}  // namespace evo::client
