// CUDA initialisation and breeding: one thread per quad (16 bytes) of a genome row.
#include "es/breed.hpp"
#include "gpu/check.cuh"

namespace evo::es {
namespace {

constexpr int kMaxGridY = 65535;

__device__ __forceinline__ Quad to_quad(float4 f) { return {{f.x, f.y, f.z, f.w}}; }
__device__ __forceinline__ float4 to_float4(const Quad& q) { return {q.v[0], q.v[1], q.v[2], q.v[3]}; }

__global__ void init_kernel(EsConstants c, PopulationView v) {
  const int q = static_cast<int>(blockIdx.x * blockDim.x + threadIdx.x);
  if (q >= quads_per_row(c)) return;
  for (int i = static_cast<int>(blockIdx.y); i < c.mu; i += static_cast<int>(gridDim.y)) {
    float4* row = reinterpret_cast<float4*>(v.genes + static_cast<std::size_t>(i) * c.row_stride);
    row[q] = to_float4(init_quad(c, i, q));
    if (q == 0) v.offspring_slot[i] = i;
  }
}

// Each thread breeds kQuadsPerThread quads of one child, blockDim apart (coalesced), and
// issues all their loads before any arithmetic so that several are in flight.
constexpr int kQuadsPerThread = 4;

__device__ __forceinline__ Quad load_crossed(const float4* a, const float4* b, int q, int cut) {
  const int k0 = 4 * q;
  if (k0 + 4 <= cut) return to_quad(__ldg(a + q));
  if (k0 >= cut) return to_quad(__ldg(b + q));
  const Quad xa = to_quad(__ldg(a + q));  // the quad that straddles the cut reads both
  const Quad xb = to_quad(__ldg(b + q));
  Quad x;
  for (int t = 0; t < 4; ++t) x.v[t] = k0 + t < cut ? xa.v[t] : xb.v[t];
  return x;
}

__global__ void breed_kernel(EsConstants c, PopulationView v, std::uint32_t g) {
  const int nq = quads_per_row(c);
  const int q0 = static_cast<int>(blockIdx.x * blockDim.x * kQuadsPerThread + threadIdx.x);
  if (q0 >= nq) return;
  const int step = static_cast<int>(blockDim.x);
  for (int j = static_cast<int>(blockIdx.y); j < c.lambda; j += static_cast<int>(gridDim.y)) {
    const int cut = v.plan_cut[j];
    const float4* a = reinterpret_cast<const float4*>(v.genes + static_cast<std::size_t>(v.plan_a[j]) * c.row_stride);
    const float4* b = reinterpret_cast<const float4*>(v.genes + static_cast<std::size_t>(v.plan_b[j]) * c.row_stride);
    float4* child = reinterpret_cast<float4*>(v.genes + static_cast<std::size_t>(v.offspring_slot[j]) * c.row_stride);
    Quad x[kQuadsPerThread];
#pragma unroll
    for (int t = 0; t < kQuadsPerThread; ++t) {
      const int q = q0 + t * step;
      if (q < nq) x[t] = load_crossed(a, b, q, cut);
    }
#pragma unroll
    for (int t = 0; t < kQuadsPerThread; ++t) {
      const int q = q0 + t * step;
      if (q < nq) {
        mutate_quad(c, g, j, q, x[t]);
        child[q] = to_float4(x[t]);
      }
    }
  }
}

dim3 row_grid(const EsConstants& c, int rows, int block, int quads_per_thread) {
  const int nq = quads_per_row(c);
  const int per_block = block * quads_per_thread;
  return dim3(static_cast<unsigned>((nq + per_block - 1) / per_block),
              static_cast<unsigned>(rows < kMaxGridY ? rows : kMaxGridY));
}

}  // namespace

int breed_cuda_max_block() {
  cudaFuncAttributes attr{};
  return cudaFuncGetAttributes(&attr, breed_kernel) == cudaSuccess ? attr.maxThreadsPerBlock : 0;
}

Status init_population_cuda(const EsConstants& c, PopulationView& v, gpu::Stream stream, int block) {
  init_kernel<<<row_grid(c, c.mu, block, 1), block, 0, stream>>>(c, v);
  return gpu::launch_status("init_kernel");
}

Status breed_cuda(const EsConstants& c, PopulationView& v, std::uint32_t g, gpu::Stream stream, int block) {
  breed_kernel<<<row_grid(c, c.lambda, block, kQuadsPerThread), block, 0, stream>>>(c, v, g);
  return gpu::launch_status("breed_kernel");
}

}  // namespace evo::es
