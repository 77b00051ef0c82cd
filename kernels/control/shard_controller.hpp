// The batched controllers of a lockstep evaluation (server/sim/lockstep_pool.hpp): every robot's
// Elman network, stepped one shard of robots at a time, so that the physics workers step one shard
// while another shard's controllers run (docs/PHYSICS.md, "The GPU controller loop").
//
//   auto gpu = make_cuda_shard_controller(shape, capacity, 2);   // or make_host_shard_controller
//   (*gpu)->begin(genomes, trials);              // robot r runs genome genomes.rows[r / trials]
//   // workers write sensors() rows first .. first + count - 1, then:
//   (*gpu)->launch(shard, first, count, reset);  // one H2D copy, the forward kernel, one D2H copy
//   (*gpu)->wait(shard);                         // actions() rows are written
//
// Both controllers compute the bits of control::elman_step_robot.
#pragma once

#include <cstdint>
#include <memory>

#include "evo/elman.hpp"
#include "evo/status.hpp"
#include "tasks/analytic.hpp"

namespace evo::control {

// Limit of a controller's shard count, quoted in error messages.
inline constexpr int kMaxShards = 64;

// Time the controllers spent, summed over launches since the controller was made, s. On the GPU
// it is device time from events (it overlaps the workers' physics); on the host, wall time.
struct ControllerTimes {
  double controller_seconds = 0.0;  // the Elman steps
  double transfer_seconds = 0.0;    // sensor and action copies (and context resets)
};

class ShardController {
 public:
  virtual ~ShardController() = default;

  // The network every robot runs.
  virtual const ElmanShape& shape() const = 0;
  // The most robots one evaluation holds.
  virtual int capacity() const = 0;
  // Shards that can be in flight at once (one stream each on the GPU).
  virtual int shards() const = 0;
  // Host arrays, robot-major, that the workers fill and read: [capacity x S] and [capacity x A]
  // (pinned memory on the GPU).
  virtual float* sensors() = 0;
  virtual float* actions() = 0;

  // Prepares an evaluation of genomes.count x trials robots: robot r runs genome
  // genomes.rows[r / trials]. The genomes live where the controller runs (device memory for
  // the GPU) and must stay unchanged until the evaluation ends.
  virtual Status begin(const tasks::GenomeBatch& genomes, int trials) = 0;
  // Starts one control step of robots [first, first + count) in shard slot `shard`: their
  // sensors rows in, their actions rows out; `reset` empties their context first (an episode's
  // first step). A slot runs one launch at a time.
  virtual Status launch(int shard, int first, int count, bool reset) = 0;
  // Waits until the slot's last launch has written its actions rows.
  virtual Status wait(int shard) = 0;
  // The time spent by every launch that was waited for.
  virtual ControllerTimes times() const = 0;
};

// The reference: each launch runs elman_step_ref on the calling thread (genomes in host memory).
Expected<std::unique_ptr<ShardController>> make_host_shard_controller(const ElmanShape& shape, int capacity,
                                                                      int shards);

// The GPU controller: device-resident genomes, sensors and actions through pinned buffers, a
// stream per shard slot; wait() blocks without spinning. Fails without a usable device, in a
// build without CUDA, or when inputs + hidden + 1 exceeds kMaxCudaHiddenRow (control/elman.hpp).
Expected<std::unique_ptr<ShardController>> make_cuda_shard_controller(const ElmanShape& shape, int capacity,
                                                                      int shards);

}  // namespace evo::control
