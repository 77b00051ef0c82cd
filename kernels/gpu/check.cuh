// Checks CUDA calls and launches, turning failures into Status.
#pragma once

#include <cuda_runtime.h>

#include <string>

#include "evo/status.hpp"

namespace evo::gpu {

// A Status for a failed CUDA call: the call's text and CUDA's own words.
inline Status cuda_status(cudaError_t err, const char* what) {
  if (err == cudaSuccess) return Status::ok();
  return internal_error(std::string(what) + ": " + cudaGetErrorName(err) + " (" + cudaGetErrorString(err) + ")");
}

// The result of the last launch on this thread.
inline Status launch_status(const char* kernel) { return cuda_status(cudaGetLastError(), kernel); }

}  // namespace evo::gpu

// Returns a Status from the enclosing function when a CUDA call fails.
#define EVO_CUDA_RETURN_IF_ERROR(call) EVO_RETURN_IF_ERROR(::evo::gpu::cuda_status((call), #call))
