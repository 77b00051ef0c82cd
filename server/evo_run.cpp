// evo-run: evolves one job in this process and shows its progress; optionally saves the champion.
//
//   evo-run --task rastrigin --dimensions 30 --generations 500 --champion best.json
//   evo-run --task walk --robot humanoid --hidden 16 --episode-seconds 5 --generations 50
//   (a champion file replays with `evoctl replay FILE`)
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <map>
#include <string>

#include "es/engine.hpp"
#include "evo/champion.hpp"
#include "evo/job_spec.hpp"
#include "progress.hpp"
#include "sim/walk_task.hpp"

namespace {

int fail(const evo::Status& s) {
  std::fprintf(stderr, "evo-run: %s: %s\n", evo::status_code_name(s.code()), s.message().c_str());
  return s.code() == evo::StatusCode::kInvalidArgument ? 2 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  evo::JobSpec spec;
  std::string champion_path;
  int every = 10;
  bool verbose = false;

  CLI::App app{"Evolve one job in-process with the evo ES engine (backends: " + evo::es::compiled_backends() + ")"};
  app.add_option("--task", spec.task, "sphere, rastrigin, rosenbrock, ackley, walk, or goal")->capture_default_str();
  app.add_option("--dimensions", spec.dimensions, "genes per genome of an analytic task")->capture_default_str();
  app.add_option("--robot", spec.walk.robot, "walk: humanoid, quadruped, or a .robot file")->capture_default_str();
  app.add_option("--hidden", spec.walk.hidden, "walk: Elman hidden neurons")->capture_default_str();
  app.add_option("--episode-seconds", spec.walk.seconds, "walk: simulated seconds per episode")->capture_default_str();
  app.add_option("--control-every", spec.walk.control_every, "walk: physics steps per controller step")
      ->capture_default_str();
  app.add_option("--placement", spec.walk.placement, "walk, goal: where controllers run: auto, cpu or gpu")
      ->transform(CLI::CheckedTransformer(std::map<std::string, evo::Placement>{
          {"auto", evo::Placement::kAuto}, {"cpu", evo::Placement::kCpu}, {"gpu", evo::Placement::kGpu}}));
  app.add_option("--population", spec.es.population, "mu: parents per generation")->capture_default_str();
  app.add_option("--offspring", spec.es.offspring, "lambda: offspring per generation (0: mu)")->capture_default_str();
  app.add_option("--generations", spec.generations, "budget in generations")->capture_default_str();
  app.add_option("--target-fitness", spec.target_fitness, "stop once the best fitness reaches this");
  app.add_option("--seed", spec.seed, "job seed: same seed, same result")->capture_default_str();
  app.add_option("--crossover-rate", spec.es.crossover_rate, "probability a pair recombines")->capture_default_str();
  app.add_option("--mutation-rate", spec.es.mutation_rate, "probability a gene mutates")->capture_default_str();
  app.add_option("--mutation-sigma", spec.es.mutation_sigma, "std of a mutation, gene units")->capture_default_str();
  app.add_option("--elite-fraction", spec.es.elite_fraction, "fraction of mu kept by rank")->capture_default_str();
  app.add_option("--shaping", spec.es.shaping, "roulette fitness shaping: minmax or rank")
      ->transform(CLI::CheckedTransformer(
          std::map<std::string, evo::Shaping>{{"minmax", evo::Shaping::kMinMax}, {"rank", evo::Shaping::kRank}}));
  app.add_option("--init", spec.init, "initial genes: uniform or normal")
      ->transform(CLI::CheckedTransformer(std::map<std::string, evo::InitDistribution>{
          {"uniform", evo::InitDistribution::kUniform}, {"normal", evo::InitDistribution::kNormal}}));
  app.add_option("--init-sigma", spec.init_sigma, "std of normal initial genes (default: range / 6)");
  app.add_option("--lower", spec.lower, "lower gene bound (default: the task's box)");
  app.add_option("--upper", spec.upper, "upper gene bound (default: the task's box)");
  app.add_option("--backend", spec.backend, "auto, cpu or cuda")
      ->transform(CLI::CheckedTransformer(std::map<std::string, evo::Backend>{
          {"auto", evo::Backend::kAuto}, {"cpu", evo::Backend::kCpu}, {"cuda", evo::Backend::kCuda}}));
  app.add_option("--threads", spec.threads, "CPU backend threads (0: one per core)")->capture_default_str();
  app.add_option("--champion", champion_path, "write the champion to this JSON file");
  app.add_option("--every", every, "print every N generations when not on a terminal")->capture_default_str();
  app.add_flag("--verbose", verbose, "log details (launch tuning, allocation)");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(verbose ? spdlog::level::info : spdlog::level::warn);

  auto model = evo::compile_job(spec);
  if (!model) return fail(model.status());
  // the walk task's physics runs on a worker pool that the engine calls for each evaluation
  std::unique_ptr<evo::sim::WalkEvaluator> walk;
  if (evo::is_robot_task(model->kind)) {
    auto created = evo::sim::WalkEvaluator::create(*model, spec.threads);
    if (!created) return fail(created.status());
    walk = std::move(*created);
  }
  auto engine = evo::es::make_engine(*model, {}, walk.get());
  if (!engine) return fail(engine.status());
  evo::es::Engine& e = **engine;
  const std::string task =
      walk ? "walk (" + model->robot->name + ", " + std::to_string(model->controller.hidden) + " hidden neurons)"
           : std::string(evo::analytic_function_name(model->task));
  std::printf("evo-run: %s, %d genes, mu=%d lambda=%d, %lld generations, seed %llu, backend %s (%s)\n", task.c_str(),
              model->length, model->mu, model->lambda, static_cast<long long>(model->generations),
              static_cast<unsigned long long>(model->seed), e.backend(), e.device().c_str());

  // the rate counts from before generation 0, whose evaluation is part of the run
  evo::ProgressLine progress(stdout, every);
  const auto start = std::chrono::steady_clock::now();
  const auto numbers = [&](const evo::es::GenerationStats& s) {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double rate = seconds > 0.0 ? static_cast<double>(s.generation) / seconds : 0.0;
    return evo::Progress{s.generation, model->generations, static_cast<double>(s.best_ever), s.mean, s.std, rate};
  };
  auto stats = e.start();
  if (!stats) return fail(stats.status());
  while (stats->generation < model->generations &&
         !(model->target_fitness && stats->best_ever >= *model->target_fitness)) {
    stats = e.step();
    if (!stats) return fail(stats.status());
    progress.update(numbers(*stats));
  }
  progress.finish(numbers(*stats));
  if (walk) {
    const auto& t = walk->totals();
    std::printf("episodes: %lld, %lld fell, %lld blew up (fitness NaN), %lld physics steps\n",
                static_cast<long long>(t.episodes), static_cast<long long>(t.falls), static_cast<long long>(t.blow_ups),
                static_cast<long long>(t.steps));
  }

  if (!champion_path.empty()) {
    auto snap = e.snapshot();
    if (!snap) return fail(snap.status());
    if (snap->champion.slot < 0) {
      std::fprintf(stderr, "evo-run: no individual had a finite fitness; no champion written\n");
      return 1;
    }
    const evo::ChampionRecord record{
        spec, e.backend(), snap->champion.generation, snap->champion.fitness, snap->champion_genes, /*job_id=*/""};
    if (auto s = evo::write_champion(champion_path, record); !s.is_ok()) return fail(s);
    std::printf("champion: fitness %.9g from generation %lld written to %s\n",
                static_cast<double>(snap->champion.fitness), static_cast<long long>(snap->champion.generation),
                champion_path.c_str());
  }
  return 0;
}
