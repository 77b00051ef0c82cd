// Argument checks that both shard controllers share (kernels/control/shard_controller.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "control/shard_controller.hpp"

namespace evo::control {

// make_*_shard_controller's arguments.
Status check_shard_controller(const ElmanShape& shape, int capacity, int shards);
// begin()'s genomes against the controller's shape.
Status check_begin(const ShardController& c, const tasks::GenomeBatch& genomes, int trials);
// launch()'s shard and slot range.
Status check_launch(const ShardController& c, int shard, int first, int count);
// begin()'s robots, as both controllers map slot tasks to them: robot r runs genome row
// genome_rows[r / trials].
struct RobotRows {
  std::vector<std::int32_t> genome_rows;  // on the host
  int trials = 1;

  int robots() const { return static_cast<int>(genome_rows.size()) * trials; }
  // The tasks of slots [first, first + count) as the Elman batch's rows and fresh flags (same
  // slots): the robot's genome row, or kIdleRow. A robot outside [0, robots()) is refused,
  // naming the slot.
  Status map(const SlotTask* tasks, int first, int count, std::int32_t* rows, std::uint8_t* fresh) const;
};

}  // namespace evo::control
