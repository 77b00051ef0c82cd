// Argument checks that both shard controllers share (kernels/control/shard_controller.cpp).
#pragma once

#include <cstdint>

#include "control/shard_controller.hpp"

namespace evo::control {

// make_*_shard_controller's arguments.
Status check_shard_controller(const ElmanShape& shape, int capacity, int shards);
// begin()'s genomes against the controller's shape.
Status check_begin(const ShardController& c, const tasks::GenomeBatch& genomes, int trials);
// launch()'s shard and slot range.
Status check_launch(const ShardController& c, int shard, int first, int count);
// The tasks of slots [first, first + count) as the Elman batch's rows and fresh flags (same
// slots): robot r's genome row genome_rows[r / trials], or kIdleRow. A robot outside
// [0, robots) is refused, naming the slot.
Status map_tasks(const SlotTask* tasks, int first, int count, const std::int32_t* genome_rows, int trials, int robots,
                 std::int32_t* rows, std::uint8_t* fresh);

}  // namespace evo::control
