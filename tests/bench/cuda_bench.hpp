// Helpers shared by the CUDA benchmarks: error checks and the card's copy bandwidth.
#pragma once

#include <cuda_runtime.h>

#include <cstdio>
#include <cstdlib>

namespace evo::bench {

// Exits with CUDA's message when a call failed (benchmarks have nothing to recover).
inline void check(cudaError_t err, const char* what) {
  if (err != cudaSuccess) {
    std::fprintf(stderr, "%s: %s\n", what, cudaGetErrorString(err));
    std::exit(1);
  }
}

// Device-to-device copy bandwidth of 1 GiB buffers, counting bytes read plus bytes written.
inline double copy_bandwidth() {
  constexpr std::size_t kBytes = std::size_t{1} << 30;
  constexpr int kReps = 20;
  void* a = nullptr;
  void* b = nullptr;
  check(cudaMalloc(&a, kBytes), "cudaMalloc");
  check(cudaMalloc(&b, kBytes), "cudaMalloc");
  check(cudaMemset(a, 1, kBytes), "cudaMemset");
  check(cudaMemcpy(b, a, kBytes, cudaMemcpyDeviceToDevice), "warm-up copy");
  cudaEvent_t start, stop;
  cudaEventCreate(&start);
  cudaEventCreate(&stop);
  cudaEventRecord(start);
  for (int r = 0; r < kReps; ++r) cudaMemcpyAsync(b, a, kBytes, cudaMemcpyDeviceToDevice);
  cudaEventRecord(stop);
  check(cudaEventSynchronize(stop), "copy");
  float ms = 0.0f;
  cudaEventElapsedTime(&ms, start, stop);
  cudaEventDestroy(start);
  cudaEventDestroy(stop);
  cudaFree(a);
  cudaFree(b);
  return 2.0 * kBytes * kReps / (ms * 1e-3);
}

}  // namespace evo::bench
