// The CUDA entry points of a build without CUDA: they say so instead of running.
#include "es/engine.hpp"

namespace evo::es {

Expected<std::unique_ptr<Engine>> make_cuda_engine(const JobModel&, const LaunchShape&, TaskEvaluator*) {
  return unavailable("backend = cuda, but this build of evo has no CUDA backend (configure with -DEVO_CUDA=ON)");
}

bool cuda_device_available() { return false; }

std::string compiled_backends() { return "cpu"; }

}  // namespace evo::es
