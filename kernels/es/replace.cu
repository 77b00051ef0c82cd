// CUDA replacement: CUB radix sort of the pool's keys, then one block that does the rest
// of the step (replace.hpp) so that a generation costs few launches at small sizes.
#include <cub/block/block_radix_sort.cuh>
#include <cub/block/block_scan.cuh>
#include <cub/device/device_radix_sort.cuh>

#include <utility>

#include "es/replace.hpp"
#include "es/select.hpp"
#include "es/stats.hpp"
#include "gpu/check.cuh"

namespace evo::es {
namespace {

constexpr int kKeyThreads = 256;
constexpr int kStepThreads = 512;  // one block; the results do not depend on this
constexpr int kScanItems = 8;
constexpr int kScanChunk = kStepThreads * kScanItems;
// pools up to this size are ranked inside the step kernel (saving two launches a generation)
constexpr int kSortItems = 4;
constexpr int kFusedSortMaxPool = kStepThreads * kSortItems;

using ScanU64 = cub::BlockScan<std::uint64_t, kStepThreads>;
using ScanI32 = cub::BlockScan<std::int32_t, kStepThreads>;
using BlockSort = cub::BlockRadixSort<std::uint32_t, kStepThreads, kSortItems, std::int32_t>;

struct StepShared {
  union {
    ScanU64::TempStorage u64;
    ScanI32::TempStorage i32;
    BlockSort::TempStorage sort;
  } scan;
};

__global__ void __launch_bounds__(kKeyThreads) key_kernel(PopulationView v, ReplaceArgs a) {
  const int e = static_cast<int>(blockIdx.x * blockDim.x + threadIdx.x);
  if (e >= a.parents_in + a.offspring_in) return;
  const float f = e < a.parents_in ? v.parent_fitness[e] : v.offspring_fitness[e - a.parents_in];
  v.keys[e] = descending_key(f);
  v.entries[e] = e;
}

// Inclusive prefix sums of value(i) for i in [0, n), chunk by chunk, each thread taking
// kScanItems consecutive items (their loads in flight together); store(i, sum) for each
// i. Returns the total to every thread.
template <class T, class Scan, class Value, class Store>
__device__ T block_inclusive_scan(typename Scan::TempStorage& tmp, int n, Value value, Store store) {
  T carry = 0;
  for (int base = 0; base < n; base += kScanChunk) {
    const int first = base + static_cast<int>(threadIdx.x) * kScanItems;
    T x[kScanItems];
#pragma unroll
    for (int t = 0; t < kScanItems; ++t) x[t] = first + t < n ? static_cast<T>(value(first + t)) : T{0};
    T inclusive[kScanItems];
    T chunk_total;
    Scan(tmp).InclusiveSum(x, inclusive, chunk_total);
#pragma unroll
    for (int t = 0; t < kScanItems; ++t) {
      if (first + t < n) store(first + t, carry + inclusive[t]);
    }
    carry += chunk_total;
    __syncthreads();
  }
  return carry;
}

// The first index in [0, n) where pred fails, for a pred true on a prefix: every thread
// probes one point per round, narrowing the bracket kStepThreads-fold per round.
template <class Pred>
__device__ int block_partition_point(int n, Pred pred) {
  int lo = 0;
  int len = n;  // the answer lies in [lo, lo + len]
  while (len > 0) {
    const int stride = (len + kStepThreads - 1) / kStepThreads;
    const int probe = lo + static_cast<int>(threadIdx.x) * stride;
    const int end = lo + len;
    const int trues = __syncthreads_count(probe < end && pred(probe));
    if (trues == 0) break;  // pred(lo) fails
    const int next_lo = lo + (trues - 1) * stride + 1;
    const int next_end = min(lo + trues * stride, end);
    lo = next_lo;
    len = next_end - next_lo;
  }
  return lo;
}

// The roulette wheel: in dynamic shared memory when it fits (binary searches then cost
// shared-memory latency, not global), else v.prefix.
extern __shared__ std::uint64_t s_wheel[];

// kFusedSort: rank the pool here (it has at most kFusedSortMaxPool entries); otherwise
// key_kernel and CUB's device radix sort have ranked it. Both sorts are stable radix
// sorts of the same keys, so they give the same order.
template <bool kFusedSort>
__global__ void __launch_bounds__(kStepThreads)
    step_kernel(EsConstants c, PopulationView v, ReplaceArgs a, bool shared_wheel) {
  __shared__ StepShared sh;
  std::uint64_t* wheel = shared_wheel ? s_wheel : v.prefix;
  const int tid = static_cast<int>(threadIdx.x);
  const int n = a.parents_in + a.offspring_in;
  // pool entries are read through these; v.parent_* are the old parents, v.next_parent_* the new
  auto slot_of = [&](int e) { return e < a.parents_in ? v.parent_slot[e] : v.offspring_slot[e - a.parents_in]; };
  auto fitness_of = [&](int e) {
    return e < a.parents_in ? v.parent_fitness[e] : v.offspring_fitness[e - a.parents_in];
  };

  // rank (entries past n sort last: their key ties the non-finite ones, their index is larger)
  if constexpr (kFusedSort) {
    std::uint32_t keys[kSortItems];
    std::int32_t entries[kSortItems];
#pragma unroll
    for (int t = 0; t < kSortItems; ++t) {
      const int e = tid * kSortItems + t;
      keys[t] = e < n ? descending_key(fitness_of(e)) : kNonFiniteKey;
      entries[t] = e;
    }
    BlockSort(sh.scan.sort).Sort(keys, entries);
#pragma unroll
    for (int t = 0; t < kSortItems; ++t) {
      const int p = tid * kSortItems + t;
      if (p < n) {
        v.sorted_keys[p] = keys[t];
        v.sorted_entries[p] = entries[t];
      }
    }
    __syncthreads();
  }

  // wheel over the ranked pool
  const int n_finite = block_partition_point(n, [&](int p) { return v.sorted_keys[p] != kNonFiniteKey; });
  const float f_best = fitness_of(v.sorted_entries[0]);
  const float f_worst = n_finite > 0 ? fitness_of(v.sorted_entries[n_finite - 1]) : f_best;
  const std::uint64_t total = block_inclusive_scan<std::uint64_t, ScanU64>(
      sh.scan.u64, n,
      [&](int p) -> std::uint64_t {
        return shaped_weight(c.shaping, fitness_of(v.sorted_entries[p]), p, n_finite, f_best, f_worst);
      },
      [&](int p, std::uint64_t s) { wheel[p] = s; });

  // elitism, then roulette (integer atomics: the counts do not depend on their order)
  for (int p = tid; p < n; p += kStepThreads) v.counts[p] = p < a.elites ? 1 : 0;
  __syncthreads();
  for (int d = tid; d < c.mu - a.elites; d += kStepThreads) {
    atomicAdd(&v.counts[roulette_pick(wheel, n, replacement_draw(c, a.generation, d, total))], 1);
  }
  __syncthreads();

  // survivors in rank order: exclusive scan of the counts gives each position's first seat
  block_inclusive_scan<std::int32_t, ScanI32>(
      sh.scan.i32, n, [&](int p) { return v.counts[p]; },
      [&](int p, std::int32_t end) {
        const int e = v.sorted_entries[p];
        const int slot = slot_of(e);
        const float f = fitness_of(e);
        for (int seat = end - v.counts[p]; seat < end; ++seat) {
          v.next_parent_slot[seat] = slot;
          v.next_parent_fitness[seat] = f;
        }
      });
  __syncthreads();
  const std::int32_t* parent_slot = v.next_parent_slot;
  const float* parent_fitness = v.next_parent_fitness;

  // champion, and the finite parents' sums in lane_sum order (warp 0)
  if (tid == 0 && n_finite > 0 && improves_champion(*v.champion, f_best)) {
    *v.champion = {slot_of(v.sorted_entries[0]), f_best, static_cast<std::int64_t>(a.generation)};
  }
  const int parents_finite = block_partition_point(c.mu, [&](int i) { return is_finite(parent_fitness[i]); });
  if (tid < kSumLanes) {
    const double mean =
        lane_sum_warp(parents_finite, [&](int i) { return static_cast<double>(parent_fitness[i]); }) / parents_finite;
    const double sq = lane_sum_warp(parents_finite, [&](int i) {
      const double d = static_cast<double>(parent_fitness[i]) - mean;
      return d * d;
    });
    if (tid == 0) {
      *v.stats = make_stats(a, *v.stats, parent_fitness, parents_finite, mean, sq, v.sorted_entries[0], *v.champion);
    }
  }

  // rows for the next offspring: the first lambda rows that nobody holds
  for (int s = tid; s < c.slots; s += kStepThreads) v.slot_used[s] = 0;
  __syncthreads();
  for (int i = tid; i < c.mu; i += kStepThreads) v.slot_used[parent_slot[i]] = 1;
  if (tid == 0 && v.champion->slot >= 0) v.slot_used[v.champion->slot] = 1;
  __syncthreads();
  block_inclusive_scan<std::int32_t, ScanI32>(
      sh.scan.i32, c.slots, [&](int s) { return 1 - v.slot_used[s]; },
      [&](int s, std::int32_t free_through) {
        if (!v.slot_used[s] && free_through <= c.lambda) v.offspring_slot[free_through - 1] = s;
      });

  // next selection: the parents' wheel, then the pairs
  const float p_best = parent_fitness[0];
  const float p_worst = parents_finite > 0 ? parent_fitness[parents_finite - 1] : p_best;
  const std::uint64_t parent_total = block_inclusive_scan<std::uint64_t, ScanU64>(
      sh.scan.u64, c.mu,
      [&](int i) -> std::uint64_t {
        return shaped_weight(c.shaping, parent_fitness[i], i, parents_finite, p_best, p_worst);
      },
      [&](int i, std::uint64_t s) { wheel[i] = s; });
  // the parent wheel must be complete before any pair reads it (the scan ends on a barrier)
  PopulationView next = v;
  next.parent_slot = v.next_parent_slot;
  for (int p = tid; 2 * p < c.lambda; p += kStepThreads) {
    write_pair(c, next, plan_pair(c, a.generation + 1, p, wheel, parent_total), p);
  }
}

}  // namespace

std::uint64_t replace_cuda_scratch_bytes(const EsConstants& c) {
  std::size_t bytes = 0;
  const int pool = c.mu + c.lambda;
  cub::DeviceRadixSort::SortPairs(nullptr, bytes, static_cast<const std::uint32_t*>(nullptr),
                                  static_cast<std::uint32_t*>(nullptr), static_cast<const std::int32_t*>(nullptr),
                                  static_cast<std::int32_t*>(nullptr), pool);
  return bytes;
}

Status prepare_replace_cuda(const EsConstants& c, ReplaceCudaResources& r) {
  int device = 0;
  int optin = 0;
  EVO_CUDA_RETURN_IF_ERROR(cudaGetDevice(&device));
  EVO_CUDA_RETURN_IF_ERROR(cudaDeviceGetAttribute(&optin, cudaDevAttrMaxSharedMemoryPerBlockOptin, device));
  const std::size_t wheel_bytes = (static_cast<std::size_t>(c.mu) + c.lambda) * sizeof(std::uint64_t);
  r.shared_wheel = wheel_bytes + sizeof(StepShared) <= static_cast<std::size_t>(optin);
  if (r.shared_wheel) {
    const int bytes = static_cast<int>(wheel_bytes);
    EVO_CUDA_RETURN_IF_ERROR(
        cudaFuncSetAttribute(step_kernel<true>, cudaFuncAttributeMaxDynamicSharedMemorySize, bytes));
    EVO_CUDA_RETURN_IF_ERROR(
        cudaFuncSetAttribute(step_kernel<false>, cudaFuncAttributeMaxDynamicSharedMemorySize, bytes));
  }
  return Status::ok();
}

Status replace_cuda(const EsConstants& c, PopulationView& v, const ReplaceArgs& a, const ReplaceCudaResources& r,
                    gpu::Stream stream) {
  const int n = a.parents_in + a.offspring_in;
  const std::size_t wheel_bytes = r.shared_wheel ? static_cast<std::size_t>(n) * sizeof(std::uint64_t) : 0;
  if (n <= kFusedSortMaxPool) {
    step_kernel<true><<<1, kStepThreads, wheel_bytes, stream>>>(c, v, a, r.shared_wheel);
  } else {
    key_kernel<<<(n + kKeyThreads - 1) / kKeyThreads, kKeyThreads, 0, stream>>>(v, a);
    EVO_RETURN_IF_ERROR(gpu::launch_status("key_kernel"));
    std::size_t bytes = r.sort_scratch_bytes;
    EVO_CUDA_RETURN_IF_ERROR(cub::DeviceRadixSort::SortPairs(r.sort_scratch, bytes, v.keys, v.sorted_keys, v.entries,
                                                             v.sorted_entries, n, 0, 32, stream));
    step_kernel<false><<<1, kStepThreads, wheel_bytes, stream>>>(c, v, a, r.shared_wheel);
  }
  EVO_RETURN_IF_ERROR(gpu::launch_status("step_kernel"));
  std::swap(v.parent_slot, v.next_parent_slot);
  std::swap(v.parent_fitness, v.next_parent_fitness);
  return Status::ok();
}

}  // namespace evo::es
