// Why the genome matrix is individual-major (kernels/es/population.hpp): the same
// crossover gather (child i copies genes [0, cut) of parent a(i) and the rest of b(i))
// in both layouts, with random parents, timed with events.
//   row-major:  gene k of genome i at i * L + k   (evo's layout; a warp reads one parent)
//   gene-major: gene k of genome i at k * N + i   (the paper's; a warp reads 32 parents)
#include <cuda_runtime.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

namespace {

__global__ void gather_rows(const float* parents, float* children, const int* a, const int* b, const int* cut,
                            int length) {
  const int i = static_cast<int>(blockIdx.y);
  for (int k = static_cast<int>(blockIdx.x * blockDim.x + threadIdx.x); k < length;
       k += static_cast<int>(gridDim.x * blockDim.x)) {
    const int src = k < cut[i] ? a[i] : b[i];
    children[static_cast<std::size_t>(i) * length + k] = parents[static_cast<std::size_t>(src) * length + k];
  }
}

__global__ void gather_genes(const float* parents, float* children, const int* a, const int* b, const int* cut, int n,
                             int length) {
  const int i = static_cast<int>(blockIdx.x * blockDim.x + threadIdx.x);
  if (i >= n) return;
  for (int k = static_cast<int>(blockIdx.y); k < length; k += static_cast<int>(gridDim.y)) {
    const int src = k < cut[i] ? a[i] : b[i];
    children[static_cast<std::size_t>(k) * n + i] = parents[static_cast<std::size_t>(k) * n + src];
  }
}

template <class Launch>
float time_ms(Launch launch) {
  cudaEvent_t start, stop;
  cudaEventCreate(&start);
  cudaEventCreate(&stop);
  launch();
  cudaEventRecord(start);
  constexpr int kReps = 10;
  for (int r = 0; r < kReps; ++r) launch();
  cudaEventRecord(stop);
  cudaEventSynchronize(stop);
  float ms = 0.0f;
  cudaEventElapsedTime(&ms, start, stop);
  return ms / kReps;
}

}  // namespace

int main() {
  std::printf("%7s %9s | %12s %12s | %s\n", "N", "L", "rows_GB/s", "genes_GB/s", "rows/genes");
  for (auto [n, length] : {std::pair{100, 65536}, {1000, 65536}, {1000, 1048576}, {10000, 4096}}) {
    const std::size_t count = static_cast<std::size_t>(n) * length;
    std::mt19937 rng(1);
    std::vector<int> a(n), b(n), cut(n);
    for (int i = 0; i < n; ++i) {
      a[i] = static_cast<int>(rng() % n);
      b[i] = static_cast<int>(rng() % n);
      cut[i] = 1 + static_cast<int>(rng() % (length - 1));
    }
    float *parents, *children;
    int *da, *db, *dc;
    cudaMalloc(&parents, count * sizeof(float));
    cudaMalloc(&children, count * sizeof(float));
    cudaMemset(parents, 0x3c, count * sizeof(float));
    cudaMalloc(&da, n * sizeof(int));
    cudaMalloc(&db, n * sizeof(int));
    cudaMalloc(&dc, n * sizeof(int));
    cudaMemcpy(da, a.data(), n * sizeof(int), cudaMemcpyHostToDevice);
    cudaMemcpy(db, b.data(), n * sizeof(int), cudaMemcpyHostToDevice);
    cudaMemcpy(dc, cut.data(), n * sizeof(int), cudaMemcpyHostToDevice);
    const float rows = time_ms([&] {
      gather_rows<<<dim3(std::min(256, (length + 255) / 256), n), 256>>>(parents, children, da, db, dc, length);
    });
    const float genes = time_ms([&] {
      gather_genes<<<dim3((n + 255) / 256, std::min(length, 65535)), 256>>>(parents, children, da, db, dc, n, length);
    });
    const double bytes = 2.0 * count * sizeof(float);
    const cudaError_t err = cudaGetLastError();
    if (err != cudaSuccess) {
      std::fprintf(stderr, "layout_bench: %s\n", cudaGetErrorString(err));
      return 1;
    }
    std::printf("%7d %9d | %12.0f %12.0f | %.1fx\n", n, length, bytes / (rows * 1e-3) / 1e9,
                bytes / (genes * 1e-3) / 1e9, genes / rows);
    cudaFree(parents);
    cudaFree(children);
    cudaFree(da);
    cudaFree(db);
    cudaFree(dc);
  }
  return 0;
}
