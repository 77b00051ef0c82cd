#include "sim/walk_task.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <utility>
#include <vector>

#include "control/elman.hpp"
#include "evo/log.hpp"
#include "evo/parallel.hpp"

namespace evo::sim {
namespace {

using Clock = std::chrono::steady_clock;

// Microseconds per call of `body`, repeated until at least `budget_us` have passed.
template <class Body>
double time_per_call_us(double budget_us, Body body) {
  const Clock::time_point t0 = Clock::now();
  std::int64_t calls = 0;
  double elapsed = 0.0;
  do {
    body();
    ++calls;
    elapsed = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  } while (elapsed < budget_us);
  return elapsed / static_cast<double>(calls);
}

}  // namespace

Status check_placement(const JobModel& m, Backend backend, bool have_device) {
  if (!is_robot_task(m.kind) || m.placement != Placement::kGpu || backend == Backend::kCuda) return Status::ok();
  if (!have_device) {
    return failed_precondition(
        "walk.placement = \"gpu\", but this machine has no usable CUDA device: use placement \"cpu\" or \"auto\"");
  }
  return failed_precondition(
      "walk.placement = \"gpu\" runs the controllers beside the population in device memory, but backend = \"cpu\" "
      "keeps it on the host: use backend \"cuda\" or \"auto\", or placement \"cpu\" or \"auto\"");
}

Expected<PlacementChoice> choose_placement(const JobModel& m, Backend backend) {
  PlacementChoice choice;
  if (!m.robot) return invalid_argument("task = \"" + m.spec.task() + "\" is not a robot task (walk, goal)");
  EVO_RETURN_IF_ERROR(check_placement(m, backend, backend == Backend::kCuda));
  if (m.placement != Placement::kAuto || backend == Backend::kCpu) {
    choice.placement = m.placement == Placement::kAuto ? Placement::kCpu : m.placement;
    return choice;
  }
  // a standing robot's physics step, and one Elman step of the job's network, on this thread
  std::optional<ThreadPhysics> physics;
  EVO_RETURN_IF_ERROR(use_ode_on_this_thread(physics));
  auto world = RobotWorld::create(*m.robot, m.physics);
  if (!world) return world.status();
  const std::vector<float> zero_actions(static_cast<std::size_t>(world->dof()), 0.0f);
  EVO_RETURN_IF_ERROR(world->apply_actions(zero_actions));
  Status stepped;
  const double step_us = time_per_call_us(2000.0, [&] {
    if (world->step_count() >= 200) world->reset();
    if (stepped.is_ok()) stepped = world->step();
  });
  EVO_RETURN_IF_ERROR(stepped);
  const ElmanShape& net = m.controller;
  const std::vector<float> genome(static_cast<std::size_t>(net.genome_length()), 0.01f);
  std::vector<float> sensors(static_cast<std::size_t>(net.inputs), 0.5f), context(static_cast<std::size_t>(net.hidden)),
      hidden(context.size()), actions(static_cast<std::size_t>(net.outputs));
  choice.controller_us = time_per_call_us(2000.0, [&] {
    control::elman_step_robot(net, genome.data(), sensors.data(), context.data(), hidden.data(), actions.data());
  });
  choice.physics_us = step_us * m.walk.control_every;
  // (a network too wide for the CUDA step's shared memory stays on the CPU)
  const bool worth_it = choice.controller_us >= kGpuControllerShare * choice.physics_us;
  choice.placement = worth_it && net.hidden_row() <= control::kMaxCudaHiddenRow ? Placement::kGpu : Placement::kCpu;
  log_info(fmt::format("placement auto: {} (an Elman step {:.1f} us, a control step's physics {:.1f} us)",
                       placement_name(choice.placement), choice.controller_us, choice.physics_us));
  return choice;
}

Expected<std::unique_ptr<control::ShardController>> make_controllers(Placement placement, const ElmanShape& net,
                                                                     int workers) {
  if (placement == Placement::kCpu) {
    return control::make_host_shard_controller(net, workers, std::min(workers, control::kMaxShards));
  }
  return control::make_cuda_shard_controller(net, kSlotsPerWorker * workers,
                                             std::min(kShardsPerWorker * workers, control::kMaxShards));
}

WalkEvaluator::WalkEvaluator(const JobModel& m, Placement placement) : model_(m), placement_(placement) {
  if (m.walk.normalize_observations) {
    running_ = ObservationStats(m.controller.inputs - (m.walk.clock_hz > 0.0 ? kClockInputs : 0));
    norm_ = running_.norm();
  }
}

Expected<std::unique_ptr<WalkEvaluator>> WalkEvaluator::create(const JobModel& m, int threads, Backend backend) {
  if (!is_robot_task(m.kind) || !m.robot) {
    return invalid_argument("task = \"" + m.spec.task() + "\" is not a robot task (walk, goal)");
  }
  auto choice = choose_placement(m, backend);
  if (!choice) return choice.status();
  std::unique_ptr<WalkEvaluator> e(new WalkEvaluator(m, choice->placement));
  const int workers = resolve_threads(threads);
  auto controllers = make_controllers(e->placement_, m.controller, workers);
  if (!controllers) return controllers.status();
  auto pool = LockstepPool::create(*m.robot, m.physics, workers);
  if (!pool) return pool.status();
  e->controllers_ = std::move(*controllers);
  e->pool_ = std::move(*pool);
  return e;
}

Status WalkEvaluator::evaluate(std::int64_t generation, const tasks::GenomeBatch& batch, float* fitness) {
  const EpisodePlan plan(model_, generation);
  const bool normalise = model_.walk.normalize_observations;
  const std::size_t robots = static_cast<std::size_t>(batch.count) * static_cast<std::size_t>(plan.episodes());
  if (normalise) {
    robot_stats_.resize(robots, ObservationStats(running_.inputs()));
    for (std::size_t r = 0; r < robots; ++r) robot_stats_[r].clear();
  }
  EpisodeStats stats;
  EVO_RETURN_IF_ERROR(pool_->evaluate(*controllers_, batch, plan, normalise ? &norm_ : nullptr,
                                      normalise ? robot_stats_.data() : nullptr, fitness, &stats));
  totals_ += stats;
  if (normalise) {
    last_norm_ = norm_;
    for (std::size_t r = 0; r < robots; ++r) running_.merge(robot_stats_[r]);
    norm_ = running_.norm();
  }
  return Status::ok();
}

std::vector<double> WalkEvaluator::state() const {
  if (!model_.walk.normalize_observations) return {};
  std::vector<double> s{running_.count()};
  s.insert(s.end(), running_.sum().begin(), running_.sum().end());
  s.insert(s.end(), running_.sum_of_squares().begin(), running_.sum_of_squares().end());
  s.insert(s.end(), champion_norm_.mean.begin(), champion_norm_.mean.end());
  s.insert(s.end(), champion_norm_.scale.begin(), champion_norm_.scale.end());
  return s;
}

Status WalkEvaluator::restore(const std::vector<double>& state) {
  const std::size_t n = static_cast<std::size_t>(running_.inputs());
  const bool normalise = model_.walk.normalize_observations;
  if (normalise ? state.size() != 1 + 2 * n && state.size() != 1 + 4 * n : !state.empty()) {
    return invalid_argument(
        "checkpoint: task_state has " + std::to_string(state.size()) + " values, the job's input statistics need " +
        (normalise ? std::to_string(1 + 2 * n) + " or, with a champion, " + std::to_string(1 + 4 * n) : "none"));
  }
  if (!normalise) return Status::ok();
  const auto part = [&](std::size_t i) {
    return state.begin() + static_cast<std::ptrdiff_t>(1 + i * n);
  };
  running_.assign(state[0], std::vector<double>(part(0), part(1)), std::vector<double>(part(1), part(2)));
  norm_ = running_.norm();
  champion_norm_ = {};
  if (state.size() == 1 + 4 * n) {
    champion_norm_.mean.assign(part(2), part(3));
    champion_norm_.scale.assign(part(3), part(4));
  }
  return Status::ok();
}

}  // namespace evo::sim
