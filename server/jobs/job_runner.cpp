#include "jobs/job_runner.hpp"

#include <chrono>
#include <memory>

#include "evo/champion.hpp"
#include "sim/walk_task.hpp"

namespace evo::jobs {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

v1::GenerationReport make_report(const es::GenerationStats& s) {
  v1::GenerationReport r;
  r.set_generation(s.generation);
  r.set_evaluations(s.evaluations);
  r.set_max(s.max);
  r.set_min(s.min);
  r.set_mean(s.mean);
  r.set_std(s.std);
  r.set_finite(s.finite);
  r.set_best_ever(s.best_ever);
  r.set_best_ever_generation(s.best_ever_generation);
  r.set_center_fitness(s.center_fitness);
  return r;
}

}  // namespace

const char* budget_reached(const JobModel& m, std::int64_t generation, float best_ever, double running_seconds) {
  if (generation >= m.generations) return "generations";
  if (m.target_fitness && best_ever >= *m.target_fitness) return "target_fitness";
  if (m.max_seconds && running_seconds >= *m.max_seconds) return "max_seconds";
  return nullptr;
}

Expected<RunResult> run_job(const RunSetup& setup, RunHooks& hooks) {
  const JobModel& m = setup.model;
  JobModel run_model = m;
  run_model.threads = setup.threads;
  std::unique_ptr<sim::WalkEvaluator> walk;
  if (is_robot_task(m.kind)) {
    // the controllers' placement depends on the backend the engine will run on
    auto backend = es::resolve_backend(run_model, es::cuda_device_available());
    if (!backend) return backend.status();
    auto created = sim::WalkEvaluator::create(m, setup.threads, *backend);
    if (!created) return created.status();
    walk = std::move(*created);
  }
  auto made = es::make_engine(run_model, {}, walk.get());
  if (!made) return made.status();
  es::Engine& engine = **made;
  hooks.started(engine.backend(), engine.device(), es::state_bytes(m), walk ? placement_name(walk->placement()) : "");

  const Clock::time_point run_start = Clock::now();
  const auto running = [&] { return setup.running_seconds + seconds_since(run_start); };
  // the champion file is rewritten only when the champion changes
  std::int64_t saved_champion_generation = -1;
  float saved_champion_fitness = 0.0f;
  // the input normalisation of the generation that bred the champion (robot jobs that normalise)
  const auto note_champion = [&](const es::GenerationStats& s) {
    if (walk && s.best_ever_generation == s.generation) walk->note_champion();
  };
  es::GenerationStats stats{};  // of the last generation done
  // the champion as of `as_of`: its file when it changed since the last call, or at the end
  const auto champion = [&](std::int64_t as_of, bool final) -> Status {
    auto copy = engine.champion();
    if (!copy) return copy.status();
    std::string file;
    const es::Champion& c = copy->champion;
    if (c.slot >= 0 && (final || c.generation != saved_champion_generation || c.fitness != saved_champion_fitness)) {
      file = format_champion(m, {m.spec, engine.backend(), c.generation, c.fitness, copy->genes, setup.id,
                                 walk ? walk->champion_norm() : ObservationNorm{}});
      saved_champion_generation = c.generation;
      saved_champion_fitness = c.fitness;
    }
    return hooks.champion(as_of, file, final);
  };
  const auto checkpoint = [&](bool final) -> Status {
    auto snap = engine.snapshot();
    if (!snap) return snap.status();
    if (walk) snap->task_state = walk->state();
    return hooks.checkpoint(*snap, final);
  };
  // the end of the run: its champion, then its state (from which ExtendJob continues)
  const auto finish = [&]() -> Status {
    EVO_RETURN_IF_ERROR(champion(stats.generation, true));
    return checkpoint(true);
  };

  // the physics part of a report: what the walk evaluator did since `before`
  const auto add_physics = [&](v1::GenerationReport& report, const sim::EpisodeStats& before) {
    if (!walk) return;
    const sim::EpisodeStats& after = walk->totals();
    report.set_physics_seconds(report.evaluation_seconds());
    report.set_episodes(after.episodes - before.episodes);
    report.set_falls(after.falls - before.falls);
    report.set_blow_ups(after.blow_ups - before.blow_ups);
    report.set_physics_steps(after.steps - before.steps);
    report.set_controller_seconds(after.controller_seconds - before.controller_seconds);
  };

  // the wall-time limit is judged on the reports' own clock, so the record shows why the job stopped
  double reported_seconds = setup.running_seconds;
  const auto report_done = [&](v1::GenerationReport& report) {
    report.set_elapsed_seconds(running());
    reported_seconds = report.elapsed_seconds();
    return hooks.generation_done(report);
  };

  if (setup.resume) {
    EVO_RETURN_IF_ERROR(engine.restore(*setup.resume));
    if (walk) EVO_RETURN_IF_ERROR(walk->restore(setup.resume->task_state));
    stats = setup.resume->stats;
    saved_champion_generation = setup.resume->champion.generation;  // kept with that checkpoint
    saved_champion_fitness = setup.resume->champion.fitness;
  } else {
    const Clock::time_point t = Clock::now();
    auto first = engine.start();
    if (!first) return first.status();
    stats = *first;
    note_champion(stats);
    v1::GenerationReport report = make_report(stats);
    report.set_evaluation_seconds(seconds_since(t));  // generation 0 is drawing and evaluating
    add_physics(report, {});
    EVO_RETURN_IF_ERROR(report_done(report));
    EVO_RETURN_IF_ERROR(champion(stats.generation, false));
    EVO_RETURN_IF_ERROR(checkpoint(false));
  }

  std::int64_t checkpointed = stats.generation;
  double checkpointed_at = reported_seconds;
  while (true) {
    if (const char* limit = budget_reached(m, stats.generation, stats.best_ever, reported_seconds)) {
      EVO_RETURN_IF_ERROR(finish());
      return RunResult{StopRequest::kNone, limit};
    }
    if (const StopRequest stop = hooks.stop_requested(); stop != StopRequest::kNone) {
      if (stop == StopRequest::kCancel) {
        EVO_RETURN_IF_ERROR(finish());
      } else if (checkpointed != stats.generation) {
        EVO_RETURN_IF_ERROR(champion(stats.generation, false));
        EVO_RETURN_IF_ERROR(checkpoint(false));
      }
      return RunResult{stop, ""};
    }

    const sim::EpisodeStats before = walk ? walk->totals() : sim::EpisodeStats{};
    const Clock::time_point t0 = Clock::now();
    EVO_RETURN_IF_ERROR(engine.evaluate());
    const Clock::time_point t1 = Clock::now();
    auto told = engine.tell();
    if (!told) return told.status();
    stats = *told;
    note_champion(stats);

    v1::GenerationReport report = make_report(stats);
    report.set_es_seconds(seconds_since(t1));
    report.set_evaluation_seconds(std::chrono::duration<double>(t1 - t0).count());
    add_physics(report, before);
    EVO_RETURN_IF_ERROR(report_done(report));
    if (stats.generation % setup.checkpoint_every != 0) continue;
    // every checkpoint_every generations the champion is kept; the state too, unless the last was too recent
    EVO_RETURN_IF_ERROR(champion(stats.generation, false));
    if (reported_seconds - checkpointed_at >= setup.checkpoint_seconds) {
      EVO_RETURN_IF_ERROR(checkpoint(false));
      checkpointed = stats.generation;
      checkpointed_at = reported_seconds;
    }
  }
}

}  // namespace evo::jobs
