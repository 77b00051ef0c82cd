// A build without CUDA has no GPU controller: it says so instead of running.
#include "control/shard_controller.hpp"

namespace evo::control {

Expected<std::unique_ptr<ShardController>> make_cuda_shard_controller(const ElmanShape&, int, int) {
  return unavailable("walk.placement = gpu, but this build of evo has no CUDA backend (configure with -DEVO_CUDA=ON)");
}

}  // namespace evo::control
