// evo-run: evolves one job in this process and shows its progress; optionally saves the champion.
//
//   evo-run --task rastrigin --dimensions 30 --generations 500 --champion best.json
//   evo-run --task walk --robot humanoid --hidden 16 --episode-seconds 5 --generations 50
//   (a champion file replays with `evoctl replay FILE`)
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <limits>
#include <string>

#include "es/engine.hpp"
#include "evo/atomic_file.hpp"
#include "evo/command_line.hpp"
#include "evo/job_spec.hpp"
#include "evo/progress.hpp"
#include "evo/spec_flags.hpp"
#include "jobs/job_runner.hpp"

namespace {

int fail(const evo::Status& s) {
  std::fprintf(stderr, "evo-run: %s: %s\n", evo::status_code_name(s.code()), s.message().c_str());
  return s.code() == evo::StatusCode::kInvalidArgument ? 2 : 1;
}

// Shows a run's progress and writes its champion at the end.
class RunPrinter final : public evo::jobs::RunHooks {
 public:
  RunPrinter(const evo::JobModel& m, std::string champion_path, int every)
      : m_(m), champion_path_(std::move(champion_path)), progress_(stdout, every) {}

  void started(const std::string& backend, const std::string& device, std::uint64_t,
               const std::string& controllers) override {
    const std::string task = evo::is_robot_task(m_.kind) ? m_.spec.task() + " (" + m_.robot->name + ", " +
                                                               std::to_string(m_.controller.hidden) + " hidden neurons)"
                                                         : std::string(evo::analytic_function_name(m_.task));
    std::printf("evo-run: %s, %d genes, mu=%d lambda=%d, %lld generations, seed %llu, backend %s (%s)%s\n",
                task.c_str(), m_.length, m_.mu, m_.lambda, static_cast<long long>(m_.generations),
                static_cast<unsigned long long>(m_.seed), backend.c_str(), device.c_str(),
                controllers.empty() ? "" : (", controllers on the " + controllers).c_str());
  }

  evo::Status generation_done(const evo::v1::GenerationReport& r) override {
    last_ = evo::progress_of(r, m_.generations);
    if (r.generation() > 0) progress_.update(last_);
    episodes_ += r.episodes();
    falls_ += r.falls();
    blow_ups_ += r.blow_ups();
    steps_ += r.physics_steps();
    return evo::Status::ok();
  }

  evo::Status champion(std::int64_t, const std::string& champion_file, bool final) override {
    if (!final || champion_path_.empty()) return evo::Status::ok();
    if (champion_file.empty()) {
      return evo::failed_precondition("no individual had a finite fitness; no champion written");
    }
    return evo::write_file_atomically(champion_path_, champion_file);
  }

  // the final checkpoint follows the final champion: its line names what was written
  evo::Status checkpoint(const evo::es::Snapshot& snapshot, bool final) override {
    if (!final || champion_path_.empty()) return evo::Status::ok();
    champion_line_ = fmt::format("champion: fitness {} from generation {} written to {}", snapshot.champion.fitness,
                                 snapshot.champion.generation, champion_path_);
    return evo::Status::ok();
  }

  evo::jobs::StopRequest stop_requested() override { return evo::jobs::StopRequest::kNone; }

  // The closing lines; the exit code.
  int finish(const std::string& budget) {
    progress_.finish(last_);
    std::printf("stopped by the budget's %s\n", budget.c_str());
    if (evo::is_robot_task(m_.kind)) {
      std::printf("episodes: %lld, %lld fell, %lld blew up (fitness NaN), %lld physics steps\n",
                  static_cast<long long>(episodes_), static_cast<long long>(falls_), static_cast<long long>(blow_ups_),
                  static_cast<long long>(steps_));
    }
    if (!champion_line_.empty()) std::printf("%s\n", champion_line_.c_str());
    return 0;
  }

 private:
  const evo::JobModel& m_;
  std::string champion_path_;
  evo::ProgressLine progress_;
  evo::Progress last_{};
  std::int64_t episodes_ = 0, falls_ = 0, blow_ups_ = 0, steps_ = 0;
  std::string champion_line_;
};

}  // namespace

int main(int argc, char** argv) {
  evo::SpecFlags flags;
  std::string champion_path;
  int every = 10;
  bool verbose = false;

  CLI::App app{"Evolve one job in-process with the evo ES engine (backends: " + evo::es::compiled_backends() + ")"};
  flags.add_to(app);
  app.add_option("--champion", champion_path, "write the champion to this JSON file");
  app.add_option("--every", every, "print every N generations when not on a terminal")->capture_default_str();
  app.add_flag("--verbose", verbose, "log details (launch tuning, allocation)");
  if (const auto rc = evo::parse_command_line(app, argc, argv)) return *rc;
  spdlog::set_level(verbose ? spdlog::level::info : spdlog::level::warn);

  evo::v1::JobSpec spec;
  if (evo::Status s = flags.apply(spec); !s.is_ok()) return fail(s);
  auto model = evo::compile_job(spec);
  if (!model) return fail(model.status());
  evo::jobs::RunSetup setup;
  setup.model = *model;
  setup.threads = model->threads;
  setup.checkpoint_every = std::numeric_limits<int>::max();  // in-process: nothing to resume from
  RunPrinter printer(*model, champion_path, every);
  const auto result = evo::jobs::run_job(setup, printer);
  if (!result) return fail(result.status());
  return printer.finish(result->budget);
}
