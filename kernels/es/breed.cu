// CUDA initialisation (a thread per quad, 16 bytes, of a genome row) and breeding (a warp per mutation segment).
#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>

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

// Each warp breeds one mutation segment (kMutationSegment genes, 128 quads) of one child, a
// lane kQuadsPerThread quads 32 apart (coalesced), and issues all their loads before any
// arithmetic so that several are in flight. A block's warps take consecutive segments.
constexpr int kQuadsPerThread = 4;
constexpr int kGenesPerThread = 4 * kQuadsPerThread;  // bits of a lane's mutation mask
constexpr int kQuadsPerWarp = 32 * kQuadsPerThread;
static_assert(4 * kQuadsPerWarp == kMutationSegment, "a warp holds one mutation segment");
constexpr int kMaxBreedBlock = 512;
constexpr unsigned kFullWarp = 0xFFFFFFFFu;

// Mutation segments a row holds, padding included: breed_kernel's warps a child.
__host__ __device__ int row_segments(const EsConstants& c) {
  return (quads_per_row(c) + kQuadsPerWarp - 1) / kQuadsPerWarp;
}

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

// This lane's mutation mask for segment s of offspring j (bit 4t + i: gene i of its quad t
// fires), and the deviates of its genes that fire in its slots of `deviates`. The warp draws
// the segment's events as for_each_mutation does, 32 at a time: lane l draws the gap of event
// base + l, a warp scan of the gaps places the events, and the lane of an event that falls in
// the segment computes its deviate and leaves it, with its bit in `masks`, for the lane that
// owns the gene. At rate 0.01 a segment has about five events, so one round does.
template <bool kFineGaps>
__device__ unsigned warp_mutation(const EsConstants& c, std::uint32_t g, int j, int s, float* deviates,
                                  unsigned* masks) {
  const int genes = segment_genes(c, s);
  if (c.mutation_threshold == 0) return 0;
  const int lane = static_cast<int>(threadIdx.x) % 32;
  const int warp_first = static_cast<int>(threadIdx.x) - lane;
  masks[threadIdx.x] = 0;
  __syncwarp();
  int last = -1;  // the segment's position of the last event placed
  for (int base = 0; last < genes; base += 32) {
    int at = mutation_gap<kFineGaps>(c, g, j, s, base + lane, genes) + 1;
    for (int d = 1; d < 32; d *= 2) {
      const int up = __shfl_up_sync(kFullWarp, at, d);
      if (lane >= d) at += up;
    }
    at += last;
    if (at < genes) {
      const int quad = at / 4;
      const int owner = warp_first + quad % 32;
      const int bit = 4 * (quad / 32) + at % 4;
      deviates[owner * kGenesPerThread + bit] = mutation_deviate(c, g, j, s * kMutationSegment + at);
      atomicOr(&masks[owner], 1u << bit);
    }
    last = __shfl_sync(kFullWarp, at, 31);
  }
  __syncwarp();
  return masks[threadIdx.x];
}

// kFineGaps: fine_gaps(c), a kernel of its own so that the usual rates run none of its code.
template <bool kFineGaps>
__global__ void __launch_bounds__(kMaxBreedBlock) breed_kernel(EsConstants c, PopulationView v, std::uint32_t g) {
  extern __shared__ float deviates[];  // [blockDim.x x kGenesPerThread], then masks [blockDim.x]
  auto* masks = reinterpret_cast<unsigned*>(deviates + blockDim.x * kGenesPerThread);
  const int nq = quads_per_row(c);
  const int segments = row_segments(c);
  const int lane = static_cast<int>(threadIdx.x) % 32;
  // the warp's child and segment (breed_cuda launches a warp for each); the whole warp leaves or stays
  const int w = static_cast<int>(blockIdx.x * (blockDim.x / 32) + threadIdx.x / 32);
  if (w >= c.lambda * segments) return;
  const int j = w / segments;
  const int s = w % segments;
  const int q0 = s * kQuadsPerWarp + lane;
  const int cut = v.plan_cut[j];
  const float4* a = reinterpret_cast<const float4*>(v.genes + static_cast<std::size_t>(v.plan_a[j]) * c.row_stride);
  const float4* b = reinterpret_cast<const float4*>(v.genes + static_cast<std::size_t>(v.plan_b[j]) * c.row_stride);
  float4* child = reinterpret_cast<float4*>(v.genes + static_cast<std::size_t>(v.offspring_slot[j]) * c.row_stride);
  Quad x[kQuadsPerThread];
#pragma unroll
  for (int t = 0; t < kQuadsPerThread; ++t) {
    const int q = q0 + 32 * t;
    if (q < nq) x[t] = load_crossed(a, b, q, cut);
  }
  const unsigned mask = warp_mutation<kFineGaps>(c, g, j, s, deviates, masks);
  const float* mine = deviates + threadIdx.x * kGenesPerThread;
#pragma unroll
  for (int t = 0; t < kQuadsPerThread; ++t) {
    const int q = q0 + 32 * t;
    if (q >= nq) continue;
#pragma unroll
    for (int i = 0; i < 4; ++i) {
      if (mask & (1u << (4 * t + i))) x[t].v[i] = apply_deviate(c, x[t].v[i], mine[4 * t + i]);
    }
    zero_padding(c, q, x[t]);
    child[q] = to_float4(x[t]);
  }
}

// init_kernel's grid for `block` threads: the quads of a row across, the rows down.
dim3 init_grid(const EsConstants& c, int block) {
  return dim3(static_cast<unsigned>((quads_per_row(c) + block - 1) / block),
              static_cast<unsigned>(c.mu < kMaxGridY ? c.mu : kMaxGridY));
}

}  // namespace

int breed_cuda_max_block() {
  int limit = kMaxBreedBlock;
  for (const void* kernel :
       {reinterpret_cast<const void*>(breed_kernel<false>), reinterpret_cast<const void*>(breed_kernel<true>)}) {
    cudaFuncAttributes attr{};
    limit = std::min(limit, cudaFuncGetAttributes(&attr, kernel) == cudaSuccess ? attr.maxThreadsPerBlock : 0);
  }
  return limit;
}

Status init_population_cuda(const EsConstants& c, PopulationView& v, gpu::Stream stream, int block) {
  init_kernel<<<init_grid(c, block), block, 0, stream>>>(c, v);
  return gpu::launch_status("init_kernel");
}

Status breed_cuda(const EsConstants& c, PopulationView& v, std::uint32_t g, gpu::Stream stream, int block) {
  const std::size_t shared = static_cast<std::size_t>(block) * (kGenesPerThread + 1) * sizeof(float);
  const std::int64_t warps = static_cast<std::int64_t>(c.lambda) * row_segments(c);  // a warp each
  if (block < 32 || block % 32 != 0 || block > kMaxBreedBlock) {
    return invalid_argument("breed block = " + std::to_string(block) +
                            " is out of range: must be a multiple of 32 in [32, " + std::to_string(kMaxBreedBlock) +
                            "]");
  }
  // the last block's warps past the end must still number below INT_MAX
  const std::int64_t most = std::numeric_limits<int>::max() - kMaxBreedBlock / 32;
  if (warps > most) {
    return invalid_argument("offspring x genome segments = " + std::to_string(warps) +
                            " is out of range for the CUDA breeding: must be at most " + std::to_string(most));
  }
  const std::int64_t per_block = block / 32;
  const auto blocks = static_cast<unsigned>((warps + per_block - 1) / per_block);
  if (fine_gaps(c)) {
    breed_kernel<true><<<blocks, block, shared, stream>>>(c, v, g);
  } else {
    breed_kernel<false><<<blocks, block, shared, stream>>>(c, v, g);
  }
  return gpu::launch_status("breed_kernel");
}

}  // namespace evo::es
