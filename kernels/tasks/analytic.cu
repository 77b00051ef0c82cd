// CUDA evaluation of the analytic functions: one warp sums one genome in lane_sum order.
#include "evo/lane_sum.hpp"
#include "gpu/check.cuh"
#include "tasks/analytic.hpp"

namespace evo::tasks {
namespace {

__global__ void analytic_kernel(AnalyticFunction f, GenomeBatch batch, float* fitness) {
  const int warps = static_cast<int>(blockDim.x) / kSumLanes;
  const int i = static_cast<int>(blockIdx.x) * warps + static_cast<int>(threadIdx.x) / kSumLanes;
  if (i >= batch.count) return;  // whole warps leave together
  const int n = batch.length;
  const float* x = batch.genes + static_cast<std::size_t>(batch.rows[i]) * batch.row_stride;
  const double sum = lane_sum_warp(n, [&](int k) {
    const bool has_next = k + 1 < n;
    return analytic_term(f, x[k], has_next ? x[k + 1] : 0.0f, has_next);
  });
  double second = 0.0;
  if (f == AnalyticFunction::kAckley) second = lane_sum_warp(n, [&](int k) { return analytic_second_term(f, x[k]); });
  if (threadIdx.x % kSumLanes == 0) fitness[i] = analytic_fitness(f, sum, second, n);
}

}  // namespace

Status evaluate_analytic_cuda(AnalyticFunction f, const GenomeBatch& batch, float* fitness, gpu::Stream stream,
                              int warps_per_block) {
  const int blocks = (batch.count + warps_per_block - 1) / warps_per_block;
  analytic_kernel<<<blocks, warps_per_block * kSumLanes, 0, stream>>>(f, batch, fitness);
  return gpu::launch_status("analytic_kernel");
}

}  // namespace evo::tasks
