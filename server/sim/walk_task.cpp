#include "sim/walk_task.hpp"

#include <utility>

#include "evo/parallel.hpp"

namespace evo::sim {

WalkEvaluator::WalkEvaluator(const JobModel& m, std::unique_ptr<WorkerPool> pool)
    : net_(m.controller),
      walk_{m.spec.walk.seconds, m.spec.walk.control_every, m.spec.walk.fall_height_fraction},
      destinations_(m.destinations),
      pool_(std::move(pool)) {}

Expected<std::unique_ptr<WalkEvaluator>> WalkEvaluator::create(const JobModel& m, int threads) {
  if (!is_robot_task(m.kind) || !m.robot) {
    return invalid_argument("task = \"" + m.spec.task + "\" is not a robot task (walk, goal)");
  }
  auto pool = WorkerPool::create(*m.robot, PhysicsParams{}, resolve_threads(threads));
  if (!pool) return pool.status();
  return std::unique_ptr<WalkEvaluator>(new WalkEvaluator(m, std::move(*pool)));
}

Status WalkEvaluator::evaluate(const tasks::GenomeBatch& batch, float* fitness) {
  EpisodeStats stats;
  EVO_RETURN_IF_ERROR(pool_->evaluate(net_, batch.genes, batch.row_stride, batch.rows, batch.count, walk_, fitness,
                                      &stats, destinations_));
  totals_.episodes += stats.episodes;
  totals_.falls += stats.falls;
  totals_.blow_ups += stats.blow_ups;
  totals_.steps += stats.steps;
  return Status::ok();
}

}  // namespace evo::sim
