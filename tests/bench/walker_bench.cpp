// walker_bench: time to a walker. Runs a preset (or a job file) from a clean start in this process, with the
// generation loop of evod, and every --check-every generations replays the champion's gait report (sim/
// gait_report.hpp: the walking check from the initial pose, robustness from perturbed starts and a long
// episode); reports the wall time, evaluations and physics steps until the first champion that walks, and the
// final gait report.
//
//   walker_bench --preset quadruped-walk --seed 1 --max-seconds 60 --json quadruped-seed1.json
//   walker_bench --preset humanoid-walk --seed 2 --max-seconds 600 --threads 16
//
// The job's budget (--generations, --max-seconds: every job-spec flag of evoctl submit is taken) ends the run
// unless a walker comes first; --keep-going runs to the budget anyway. Exit code 0 when a walker was found, 3 when
// the budget ran out without one, 2 on bad input, 1 on errors.
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "evo/champion.hpp"
#include "evo/command_line.hpp"
#include "evo/job_spec.hpp"
#include "evo/spec_flags.hpp"
#include "evo_client.hpp"
#include "jobs/job_runner.hpp"
#include "sim/gait_report.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// What the run saw, generation by generation, and the first walker.
class WalkerWatch final : public evo::jobs::RunHooks {
 public:
  WalkerWatch(const evo::JobModel& m, bool keep_going) : m_(m), keep_going_(keep_going), start_(Clock::now()) {}

  void started(const std::string& backend, const std::string& device, std::uint64_t,
               const std::string& controllers) override {
    backend_ = backend;
    device_ = device;
    controllers_ = controllers;
  }

  evo::Status generation_done(const evo::v1::GenerationReport& r) override {
    steps_ += r.physics_steps();
    evaluations_ = r.evaluations();
    generations_.push_back({{"generation", r.generation()},
                            {"best", r.best_ever()},
                            {"max", r.max()},
                            {"mean", r.mean()},
                            {"falls", r.falls()},
                            {"episodes", r.episodes()},
                            {"seconds", seconds_since(start_) - check_seconds_}});
    std::printf("generation %4lld  best %9.4f  max %9.4f  mean %9.4f  falls %4lld/%-4lld  %7.1f s\n",
                static_cast<long long>(r.generation()), static_cast<double>(r.best_ever()),
                static_cast<double>(r.max()), r.mean(), static_cast<long long>(r.falls()),
                static_cast<long long>(r.episodes()), seconds_since(start_));
    std::fflush(stdout);
    return evo::Status::ok();
  }

  evo::Status checkpoint(const evo::es::Snapshot&, bool) override { return evo::Status::ok(); }

  evo::Status champion(std::int64_t as_of, const std::string& champion_file, bool final) override {
    if (!champion_file.empty()) champion_file_ = champion_file;
    if (champion_file_.empty() || (walker_ && !final)) return evo::Status::ok();
    // the evolution's clock stops while the report is simulated
    const Clock::time_point t0 = Clock::now();
    auto champion = evo::parse_champion(champion_file_, "the champion");
    if (!champion) return champion.status();
    auto report = evo::sim::gait_report(m_, champion->genes, champion->norm);
    if (!report) return report.status();
    check_seconds_ += seconds_since(t0);
    last_report_ = *report;
    last_generation_ = as_of;
    const std::string destinations =
        report->goal_misses.empty()
            ? ""
            : fmt::format(", destinations reached {} of {}", report->goal_reached, report->goal_misses.size());
    std::printf("check at generation %lld: champion of generation %lld, %.2f m%s, %s\n", static_cast<long long>(as_of),
                static_cast<long long>(champion->generation), report->walk.result.distance, destinations.c_str(),
                report->walks()     ? "WALKS"
                : report->overfit() ? "passes from the initial pose only"
                                    : "does not walk");
    std::fflush(stdout);
    if (report->walks() && !walker_) {
      walker_ = json{{"generation", as_of},
                     {"bred_generation", champion->generation},
                     {"wall_seconds", seconds_since(start_) - check_seconds_},
                     {"evaluations", evaluations_},
                     {"physics_steps", steps_}};
      walker_file_ = champion_file_;
    }
    return evo::Status::ok();
  }

  evo::jobs::StopRequest stop_requested() override {
    return walker_ && !keep_going_ ? evo::jobs::StopRequest::kCancel : evo::jobs::StopRequest::kNone;
  }

  const std::optional<json>& walker() const { return walker_; }
  const std::string& walker_file() const { return walker_file_; }
  const std::string& champion_file() const { return champion_file_; }

  json summary(double wall) const {
    json j = {{"backend", backend_},
              {"device", device_},
              {"controllers", controllers_},
              {"wall_seconds", wall - check_seconds_},
              {"check_seconds", check_seconds_},
              {"evaluations", evaluations_},
              {"physics_steps", steps_},
              {"physics_steps_per_second", steps_ / std::max(wall - check_seconds_, 1e-9)},
              {"generations", generations_},
              {"walker", walker_ ? *walker_ : json(nullptr)}};
    if (last_report_) {
      j["final_gait"] = json::parse(evo::sim::gait_report_json(*last_report_));
      j["final_gait_generation"] = last_generation_;
    }
    return j;
  }

  const std::optional<evo::sim::GaitReport>& last_report() const { return last_report_; }

 private:
  const evo::JobModel& m_;
  bool keep_going_;
  Clock::time_point start_;
  std::string backend_, device_, controllers_;
  std::int64_t steps_ = 0, evaluations_ = 0, last_generation_ = -1;
  double check_seconds_ = 0.0;
  json generations_ = json::array();
  std::string champion_file_, walker_file_;
  std::optional<json> walker_;
  std::optional<evo::sim::GaitReport> last_report_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"walker_bench: time to a walker (a champion that passes the walking check, robustly)"};
  std::string job_file, preset_name, json_path, champion_path;
  int check_every = 5;
  bool keep_going = false;
  evo::SpecFlags flags;
  app.add_option("JOB_FILE", job_file, "job file (evo.v1.JobSpec in protobuf's JSON mapping)");
  std::string presets;
  for (const auto& n : evo::client::preset_names()) presets += (presets.empty() ? "" : ", ") + n;
  app.add_option("--preset", preset_name, "start from a named spec: " + presets);
  flags.add_to(app);
  app.add_option("--check-every", check_every, "generations between the champion's gait reports")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_flag("--keep-going", keep_going, "run to the budget even after a walker is found");
  app.add_option("--json", json_path, "write the run's record here");
  app.add_option("--champion", champion_path, "write the first walker's (else the last) champion file here");
  if (const auto rc = evo::parse_command_line(app, argc, argv)) return *rc;
  spdlog::set_level(spdlog::level::warn);

  auto spec = evo::client::build_job_spec(job_file, preset_name, flags);
  if (!spec) {
    std::fprintf(stderr, "walker_bench: %s\n", spec.status().message().c_str());
    return 2;
  }
  auto model = evo::compile_job(*spec);
  if (!model) {
    std::fprintf(stderr, "walker_bench: %s\n", model.status().message().c_str());
    return 2;
  }
  if (!evo::is_robot_task(model->kind)) {
    std::fprintf(stderr, "walker_bench: task = \"%s\" is not a robot task (walk, goal)\n", model->spec.task().c_str());
    return 2;
  }
  fmt::print("walker_bench: {}, {}, {}, {} genes, {} evaluated per generation, seed {}\n", model->spec.task(),
             model->robot->name, model->spec.es().strategy(), model->length, model->lambda, model->seed);

  evo::jobs::RunSetup setup;
  setup.model = *model;
  setup.threads = model->threads;
  setup.checkpoint_every = check_every;
  WalkerWatch watch(*model, keep_going);
  const Clock::time_point t0 = Clock::now();
  const auto result = evo::jobs::run_job(setup, watch);
  const double wall = seconds_since(t0);
  if (!result) {
    std::fprintf(stderr, "walker_bench: %s\n", result.status().message().c_str());
    return 1;
  }
  const json record = watch.summary(wall);
  if (watch.last_report()) std::printf("%s", evo::sim::gait_report_text(*watch.last_report(), model->check).c_str());
  if (watch.walker()) {
    fmt::print("walker: generation {}, {:.1f} s, {} evaluations, {} physics steps ({:.0f} steps/s)\n",
               (*watch.walker())["generation"].get<std::int64_t>(), (*watch.walker())["wall_seconds"].get<double>(),
               (*watch.walker())["evaluations"].get<std::int64_t>(),
               (*watch.walker())["physics_steps"].get<std::int64_t>(),
               record["physics_steps_per_second"].get<double>());
  } else {
    fmt::print("no walker within the budget ({:.1f} s, {} evaluations)\n", record["wall_seconds"].get<double>(),
               record["evaluations"].get<std::int64_t>());
  }
  if (!json_path.empty()) std::ofstream(json_path) << record.dump(1) << "\n";
  const std::string& champion = watch.walker() ? watch.walker_file() : watch.champion_file();
  if (!champion_path.empty() && !champion.empty()) std::ofstream(champion_path) << champion;
  return watch.walker() ? 0 : 3;
}
