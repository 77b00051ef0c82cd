// CUDA initialisation (a thread per quad, 16 bytes, of a genome row) and breeding (kQuadsPerThread quads a thread).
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
constexpr int kGenesPerThread = 4 * kQuadsPerThread;  // bits of a thread's mutation mask
constexpr int kMaxBreedBlock = 512;
constexpr unsigned kFullWarp = 0xFFFFFFFFu;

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

// The warp's numbering of its lanes' items, an item being a set bit of a lane's mask: lane by
// lane, in bit order within a lane. `first` is this lane's first number.
struct WarpNumbering {
  int first, total;
};
__device__ __forceinline__ WarpNumbering number_items(int count) {
  const int lane = static_cast<int>(threadIdx.x) % 32;
  int inclusive = count;
  for (int d = 1; d < 32; d *= 2) {
    const int up = __shfl_up_sync(kFullWarp, inclusive, d);
    if (lane >= d) inclusive += up;
  }
  return {inclusive - count, __shfl_sync(kFullWarp, inclusive, 31)};
}

// The lane holding item e of the numbering: the last lane whose first number is <= e. Every lane
// calls it (it shuffles).
__device__ __forceinline__ int item_owner(const WarpNumbering& n, int e) {
  int owner = 0;
  for (int s = 16; s >= 1; s /= 2) {
    const int probe = __shfl_sync(kFullWarp, n.first, (owner + s) & 31);
    if (owner + s < 32 && probe <= e) owner += s;
  }
  return owner;
}

// The position of set bit `rank` (from the lowest) of m.
__device__ __forceinline__ int nth_set_bit(unsigned m, int rank) {
  for (int r = 0; r < rank; ++r) m &= m - 1;
  return __ffs(static_cast<int>(m)) - 1;
}

// This lane's mutation mask (bit 4t + i: gene i of its quad t fires, as in breed_ref),
// its draws made by the whole warp: a draw per quad would run with every lane busy once per
// quad, where most quads (96% at rate 0.01) have no gene that fires. For each t the warp holds
// 32 consecutive quads from a multiple of 32, eight groups of quads_that_mutate, so lane l
// draws group l % 8 of t = l / 8; then the warp numbers the quads that have a gene that fires
// and lane e draws genes_that_mutate for quad e (then e + 32, ...), as warp_deviates does for
// the deviates. One or two draws a lane where each quad drew one.
__device__ unsigned warp_mutation_mask(const EsConstants& c, std::uint32_t g, int j, int q0, int step, int nq) {
  const int lane = static_cast<int>(threadIdx.x) % 32;
  const int warp_q0 = q0 - lane;
  static_assert(kQuadsPerThread * 8 == 32, "a lane draws one group of four quads");
  const int group = (warp_q0 + (lane / 8) * step) / 4 + lane % 8;
  const unsigned group_bits = 4 * group < nq ? quads_that_mutate(c, g, j, group) : 0u;
  unsigned mutating = 0;  // bit t: this lane's quad t has a gene that fires
#pragma unroll
  for (int t = 0; t < kQuadsPerThread; ++t) {
    const unsigned bits = __shfl_sync(kFullWarp, group_bits, t * 8 + lane / 4);
    if (q0 + t * step < nq && ((bits >> (lane % 4)) & 1u)) mutating |= 1u << t;
  }
  const int count = __popc(mutating);
  const WarpNumbering n = number_items(count);
  unsigned mask = 0;
  for (int base = 0; base < n.total; base += 32) {
    const int e = base + lane;  // quad e of the warp's numbering
    const int owner = item_owner(n, e);
    const unsigned m = __shfl_sync(kFullWarp, mutating, owner);
    const int rank = e - __shfl_sync(kFullWarp, n.first, owner);
    unsigned genes = 0;
    if (e < n.total) genes = genes_that_mutate(c, g, j, warp_q0 + owner + nth_set_bit(m, rank) * step);
    // this lane's quads numbered in [base, base + 32) come from lanes (number - base)
    unsigned mine = mutating;
#pragma unroll
    for (int r = 0; r < kQuadsPerThread; ++r) {
      const int number = n.first + r;
      const unsigned from = __shfl_sync(kFullWarp, genes, (number - base) & 31);
      if (r < count && number >= base && number < base + 32) mask |= from << (4 * (__ffs(static_cast<int>(mine)) - 1));
      if (r < count) mine &= mine - 1;
    }
  }
  return mask;
}

// Mutation deviates, computed by the whole warp: with rate 0.01 most warps hold a few
// mutated genes among their 512, and computing each deviate where its gene lives would
// run the polar method once per gene position with the other lanes idle. Instead the
// warp numbers its events, lane l computes event l (then l + 32, ...), and writes the
// deviate to its owner's slot in shared memory; owners apply them from there.
__device__ void warp_deviates(const EsConstants& c, std::uint32_t g, int j, int q0, int step, unsigned mask,
                              float* deviates) {
  const int lane = static_cast<int>(threadIdx.x) % 32;
  const WarpNumbering n = number_items(__popc(mask));
  const int warp_first = static_cast<int>(threadIdx.x) - lane;
  for (int base = 0; base < n.total; base += 32) {
    const int e = base + lane;  // event e of the warp's numbering
    const int owner = item_owner(n, e);
    const unsigned m = __shfl_sync(kFullWarp, mask, owner);
    const int rank = e - __shfl_sync(kFullWarp, n.first, owner);
    if (e < n.total) {
      const int bit = nth_set_bit(m, rank);
      const int q = q0 + (owner - lane) + (bit / 4) * step;  // the owner's quad, not ours
      deviates[(warp_first + owner) * kGenesPerThread + bit] = mutation_deviate(c, g, j, 4 * q + bit % 4);
    }
  }
  __syncwarp();
}

__global__ void __launch_bounds__(kMaxBreedBlock) breed_kernel(EsConstants c, PopulationView v, std::uint32_t g) {
  extern __shared__ float deviates[];  // [blockDim.x x kGenesPerThread]
  const int nq = quads_per_row(c);
  const int q0 = static_cast<int>(blockIdx.x * blockDim.x * kQuadsPerThread + threadIdx.x);
  const int step = static_cast<int>(blockDim.x);
  // whole warps stay to the end: the deviate exchange needs every lane
  if (__all_sync(kFullWarp, q0 >= nq)) return;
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
    const unsigned mask = warp_mutation_mask(c, g, j, q0, step, nq);
    if (__any_sync(kFullWarp, mask != 0)) warp_deviates(c, g, j, q0, step, mask, deviates);
    float* mine = deviates + threadIdx.x * kGenesPerThread;
#pragma unroll
    for (int t = 0; t < kQuadsPerThread; ++t) {
      const int q = q0 + t * step;
      if (q >= nq) continue;
#pragma unroll
      for (int i = 0; i < 4; ++i) {
        if (mask & (1u << (4 * t + i))) x[t].v[i] = apply_deviate(c, x[t].v[i], mine[4 * t + i]);
      }
      zero_padding(c, q, x[t]);
      child[q] = to_float4(x[t]);
    }
    __syncwarp();  // the deviate slots are reused by the next child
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
  const int limit = cudaFuncGetAttributes(&attr, breed_kernel) == cudaSuccess ? attr.maxThreadsPerBlock : 0;
  return limit < kMaxBreedBlock ? limit : kMaxBreedBlock;
}

Status init_population_cuda(const EsConstants& c, PopulationView& v, gpu::Stream stream, int block) {
  init_kernel<<<row_grid(c, c.mu, block, 1), block, 0, stream>>>(c, v);
  return gpu::launch_status("init_kernel");
}

Status breed_cuda(const EsConstants& c, PopulationView& v, std::uint32_t g, gpu::Stream stream, int block) {
  const std::size_t shared = static_cast<std::size_t>(block) * kGenesPerThread * sizeof(float);
  breed_kernel<<<row_grid(c, c.lambda, block, kQuadsPerThread), block, shared, stream>>>(c, v, g);
  return gpu::launch_status("breed_kernel");
}

}  // namespace evo::es
