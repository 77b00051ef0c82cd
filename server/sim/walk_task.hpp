// The robot tasks (walk, goal) as the ES engine sees them: a TaskEvaluator that runs each
// genome's episodes on ODE worker threads in lockstep with the controllers, which run where
// walk.placement says: on the workers (cpu), or batched on the GPU (gpu; docs/PHYSICS.md).
#pragma once

#include <memory>

#include "control/shard_controller.hpp"
#include "es/engine.hpp"
#include "evo/job_spec.hpp"
#include "sim/episode.hpp"
#include "sim/lockstep_pool.hpp"

namespace evo::sim {

// The GPU controller loop's layout (LockstepPool): shards per worker, so that each worker has a
// group of its own with two shards in flight (one shard's controllers run while it steps the
// other), and controller slots per worker: the robots each worker keeps in flight.
inline constexpr int kShardsPerWorker = 2;
inline constexpr int kSlotsPerWorker = 16;
// placement auto picks the GPU when one Elman step costs a worker at least this share of the
// physics time of a control step: about what the lockstep loop itself lost against the physics
// alone on the H100 box (docs/PHYSICS.md, "Placement").
inline constexpr double kGpuControllerShare = 0.3;

// The controllers of `placement` (kCpu or kGpu) for `workers` physics workers. kCpu: the host
// reference with a slot and a shard per worker, so that each worker is a group of its own stepping
// one world, its Elman step inside launch() (nothing to overlap); kGpu: the CUDA controllers with
// kSlotsPerWorker slots and kShardsPerWorker shards per worker.
Expected<std::unique_ptr<control::ShardController>> make_controllers(Placement placement, const ElmanShape& net,
                                                                     int workers);

// What placement auto measured and chose.
struct PlacementChoice {
  Placement placement = Placement::kCpu;
  double controller_us = 0.0;  // one Elman step on this thread, µs
  double physics_us = 0.0;     // control_every physics steps of a standing robot on this thread, µs
};

// Why a robot job's walk.placement cannot run on `backend` (resolved: cpu or cuda) on a machine with or without
// a usable CUDA device (FAILED_PRECONDITION: gpu needs the CUDA backend), or ok; ok for analytic jobs.
Status check_placement(const JobModel& m, Backend backend, bool have_device);

// The placement of a robot job on `backend`: walk.placement when it is cpu or gpu; for auto, the
// CPU on the CPU backend, and on CUDA the GPU when controller_us >= kGpuControllerShare x physics_us,
// both timed here, and the network fits the CUDA step (the choice changes no result, only the speed).
Expected<PlacementChoice> choose_placement(const JobModel& m, Backend backend);

// Evaluates controllers of a walk or goal job: each genome runs its generation's episodes (EpisodePlan)
// and gets their combined fitness (walk.fitness, walk.aggregate); NaN on a blow-up. With
// walk.normalize_observations, a generation's inputs are normalised by the running statistics of every
// earlier generation's inputs (the robots' sums added in robot order, so that no thread count or
// placement changes them).
class WalkEvaluator final : public es::TaskEvaluator {
 public:
  // `threads` workers (0: one per core) for the job's robot and episode settings, the controllers
  // placed by choose_placement for `backend` (the engine's, resolved).
  static Expected<std::unique_ptr<WalkEvaluator>> create(const JobModel& m, int threads, Backend backend);

  bool reads_device_genomes() const override { return placement_ == Placement::kGpu; }
  Status evaluate(std::int64_t generation, const tasks::GenomeBatch& batch, float* fitness) override;

  // Where the controllers run: kCpu or kGpu.
  Placement placement() const { return placement_; }
  // Episodes, falls, blow-ups and physics steps over every evaluation so far.
  const EpisodeStats& totals() const { return totals_; }

  // The input normalisation the last evaluation ran with (empty without walk.normalize_observations):
  // what a champion of that generation is replayed with.
  const ObservationNorm& last_norm() const { return last_norm_; }
  // The caller says that the last evaluation bred the champion: its normalisation becomes the champion's,
  // what the champion file records.
  void note_champion() { champion_norm_ = last_norm_; }
  const ObservationNorm& champion_norm() const { return champion_norm_; }

  // The running input statistics and the champion's normalisation, as numbers for a checkpoint (the
  // count, the sums, the sums of squares, then the champion's means and scales, none before a champion;
  // empty without normalisation), and their restoration, which refuses another size.
  std::vector<double> state() const;
  Status restore(const std::vector<double>& state);

 private:
  WalkEvaluator(const JobModel& m, Placement placement);

  JobModel model_;
  Placement placement_;
  ObservationStats running_;                   // every evaluation's inputs so far
  ObservationNorm norm_;                       // what running_ gives: the next evaluation's
  ObservationNorm last_norm_;                  // the last evaluation's
  ObservationNorm champion_norm_;              // the evaluation's that bred the champion
  std::vector<ObservationStats> robot_stats_;  // [robots] one evaluation's, reused
  std::unique_ptr<LockstepPool> pool_;
  std::unique_ptr<control::ShardController> controllers_;  // the placement's
  EpisodeStats totals_;
};

}  // namespace evo::sim
