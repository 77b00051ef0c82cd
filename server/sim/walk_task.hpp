// The robot tasks (walk, goal) as the ES engine sees them: a HostEvaluator that runs each
// genome's episodes on a worker pool of ODE threads.
#pragma once

#include <memory>

#include "es/engine.hpp"
#include "evo/job_spec.hpp"
#include "sim/episode.hpp"
#include "sim/worker_pool.hpp"

namespace evo::sim {

// Evaluates controllers of a walk job (fitness: forward distance walked) or a goal job (mean
// fraction of the distance to each destination closed); NaN on a blow-up.
class WalkEvaluator final : public es::HostEvaluator {
 public:
  // A pool of `threads` workers (0: one per core) for the job's robot and episode settings.
  static Expected<std::unique_ptr<WalkEvaluator>> create(const JobModel& m, int threads);

  Status evaluate(const tasks::GenomeBatch& batch, float* fitness) override;

  // Episodes, falls, blow-ups and physics steps over every evaluation so far.
  const EpisodeStats& totals() const { return totals_; }

 private:
  WalkEvaluator(const JobModel& m, std::unique_ptr<WorkerPool> pool);

  ElmanShape net_;
  WalkParams walk_;
  std::vector<Destination> destinations_;  // goal task: one per trial; empty for walk
  std::unique_ptr<WorkerPool> pool_;
  EpisodeStats totals_;
};

}  // namespace evo::sim
