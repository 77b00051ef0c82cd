// Argument checks that both shard controllers share (kernels/control/shard_controller.cpp).
#pragma once

#include "control/shard_controller.hpp"

namespace evo::control {

// make_*_shard_controller's arguments.
Status check_shard_controller(const ElmanShape& shape, int capacity, int shards);
// begin()'s genomes against the controller's shape and capacity.
Status check_begin(const ShardController& c, const tasks::GenomeBatch& genomes, int trials);
// launch()'s slot and robot range against an evaluation of `robots` robots.
Status check_launch(const ShardController& c, int robots, int shard, int first, int count);

}  // namespace evo::control
