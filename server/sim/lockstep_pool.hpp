// Physics workers in lockstep with batched controllers (docs/PHYSICS.md, "The GPU controller loop").
//
//   auto gpu = control::make_cuda_shard_controller(shape, capacity, 2);
//   auto pool = LockstepPool::create(model, PhysicsParams{}, 16);
//   (*pool)->evaluate(**gpu, genomes, WalkParams{}, fitness, &stats);   // genomes on the device
//
// One world per robot (a genome's episode, or one trial of it), built once and reset per episode.
// The robots are split into controller.shards() contiguous shards; robot i of a shard is stepped
// by worker i % threads for its whole episode. Per control step and shard: the workers read the
// sensors into the controller's host buffer, the controller runs every robot of the shard in one
// launch, the workers apply its actions and step the physics control_every times. While one
// shard's controllers run, the workers step the next shard.
//
// A robot's fitness is the same bits as run_walk_episode gives it (the Episode loop, the same
// Elman arithmetic): it depends on neither the thread count, the shard count nor the controller.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "control/shard_controller.hpp"
#include "evo/job_spec.hpp"
#include "evo/robot.hpp"
#include "evo/status.hpp"
#include "sim/episode.hpp"
#include "sim/worker_pool.hpp"
#include "sim/world.hpp"

namespace evo::sim {

class LockstepPool {
 public:
  // Starts `threads` workers (in [1, kMaxWorkerThreads]) for one robot model and physics params;
  // worlds are built by the workers on first use; calls init_ode_process().
  static Expected<std::unique_ptr<LockstepPool>> create(const RobotModel& model, const PhysicsParams& params,
                                                        int threads);

  // Stops the workers; each destroys the worlds it built.
  ~LockstepPool();
  LockstepPool(const LockstepPool&) = delete;
  LockstepPool& operator=(const LockstepPool&) = delete;

  // Runs one episode per genome genomes.rows[i] (in the controller's memory) and destination
  // (none: the walk task), writing fitness[i] (host), the mean over the trials for the goal task.
  // stats_out (may be null) gets this call's totals; returns the error of the lowest failing
  // genome (every episode runs to its end, so the error depends on no timing), or the
  // controller's, which ends the evaluation. One call at a time runs; concurrent callers wait.
  Status evaluate(control::ShardController& controller, const tasks::GenomeBatch& genomes, const WalkParams& walk,
                  float* fitness, EpisodeStats* stats_out, const std::vector<Destination>& destinations = {});

  // The number of worker threads.
  int threads() const { return static_cast<int>(workers_.size()); }

 private:
  static constexpr int kShardOver = 1 << 30;  // a shard's go_ once none of its robots runs

  struct Shard {
    int first = 0;        // robots [first, first + count)
    int count = 0;
    int go = 0;           // the control step its workers may run next, or kShardOver
    int arrived = 0;      // workers done with the current step
    int running = 0;      // its robots still running after the current step
  };

  LockstepPool(const RobotModel& model, const PhysicsParams& params);
  void worker_main(int index);
  // One worker's part of the current evaluation.
  void run_worker(int index);
  // The coordinator's part (evaluate's thread): a launch per shard and control step.
  Status coordinate(control::ShardController& controller);
  void record_error(int robot, const Status& error);

  RobotModel model_;
  PhysicsParams params_;
  std::vector<std::thread> workers_;
  std::mutex evaluate_mutex_;  // one evaluate() at a time

  std::mutex mutex_;                 // guards everything below
  std::condition_variable wake_;     // workers: a new evaluation, a shard's go, or stop
  std::condition_variable arrived_;  // the coordinator: a worker finished a shard's step, or started/finished
  bool stop_ = false;
  std::int64_t evaluation_ = 0;  // evaluations handed out so far
  int started_ = 0;              // workers that are ready (ODE thread data)
  Status start_error_;
  int finished_ = 0;             // workers done with the current evaluation
  std::vector<Shard> shards_;
  // the current evaluation, written before evaluation_ moves
  WalkParams walk_;
  const Destination* destinations_ = nullptr;  // [trials], or null for the walk task
  int trials_ = 1;
  int inputs_ = 0;   // the controller's S and A: a robot's sensors and actions rows
  int outputs_ = 0;
  float* sensors_ = nullptr;  // the controller's host buffers
  const float* actions_ = nullptr;
  int error_robot_ = -1;  // lowest failing robot of the evaluation, -1 when none
  Status error_;

  // per robot, reused across evaluations: its world (built by the worker that first owns it) and episode
  std::vector<std::optional<RobotWorld>> worlds_;
  std::vector<Episode> episodes_;
  std::vector<float> robot_fitness_;  // [robots]
  std::vector<char> failed_;          // [robots] 1: its step failed (error_ has the lowest such robot's)
};

}  // namespace evo::sim
