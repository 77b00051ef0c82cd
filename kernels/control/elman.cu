// CUDA batched Elman step: a block per robot; a warp computes one neuron's lane_sum.
#include <string>

#include "control/elman.hpp"
#include "gpu/check.cuh"

namespace evo::control {
namespace {

__global__ void elman_kernel(ElmanBatch b) {
  extern __shared__ float inputs[];  // [S + H + 1]: sensors, context (then hidden), 1
  const ElmanShape s = b.shape;
  const int r = static_cast<int>(blockIdx.x);
  const std::int32_t row = b.rows[r];
  if (row == kIdleRow) return;
  const int warp = static_cast<int>(threadIdx.x) / kSumLanes;
  const int warps = static_cast<int>(blockDim.x) / kSumLanes;
  const float* w = b.genes + static_cast<std::int64_t>(row) * b.row_stride;
  float* context = b.context + static_cast<std::int64_t>(r) * s.hidden;
  const bool fresh = b.fresh != nullptr && b.fresh[r];
  const int n_in = s.hidden_row();
  for (int k = static_cast<int>(threadIdx.x); k < n_in; k += static_cast<int>(blockDim.x)) {
    inputs[k] = k < s.inputs ? b.sensors[static_cast<std::int64_t>(r) * s.inputs + k]
                             : (k < s.inputs + s.hidden ? (fresh ? 0.0f : context[k - s.inputs]) : 1.0f);
  }
  __syncthreads();
  // hidden layer: new state straight to the context (the old one is in shared memory)
  for (int i = warp; i < s.hidden; i += warps) {
    const float* wi = w + static_cast<std::int64_t>(i) * n_in;
    const double sum =
        lane_sum_warp(n_in, [&](int k) { return static_cast<double>(__ldg(wi + k)) * static_cast<double>(inputs[k]); });
    if (threadIdx.x % kSumLanes == 0) context[i] = hd_tanh(sum);
  }
  __syncthreads();
  // output layer over the new hidden state, read back through shared memory
  float* h = inputs;  // reuse: [H] then 1
  for (int k = static_cast<int>(threadIdx.x); k <= s.hidden; k += static_cast<int>(blockDim.x)) {
    h[k] = k < s.hidden ? context[k] : 1.0f;
  }
  __syncthreads();
  for (int o = warp; o < s.outputs; o += warps) {
    const float* wo = w + s.output_offset(o);
    const double sum = lane_sum_warp(
        s.output_row(), [&](int k) { return static_cast<double>(__ldg(wo + k)) * static_cast<double>(h[k]); });
    if (threadIdx.x % kSumLanes == 0) b.actions[static_cast<std::int64_t>(r) * s.outputs + o] = hd_tanh(sum);
  }
}

}  // namespace

Status elman_step_cuda(const ElmanBatch& b, gpu::Stream stream, int warps_per_block) {
  if (b.count == 0) return Status::ok();
  if (b.shape.hidden_row() > kMaxCudaHiddenRow) {
    return invalid_argument("controller inputs + hidden + 1 = " + std::to_string(b.shape.hidden_row()) +
                            " is out of range for the CUDA controller: must be at most " +
                            std::to_string(kMaxCudaHiddenRow));
  }
  const std::size_t shared = static_cast<std::size_t>(b.shape.hidden_row()) * sizeof(float);
  elman_kernel<<<b.count, warps_per_block * kSumLanes, shared, stream>>>(b);
  return gpu::launch_status("elman_kernel");
}

}  // namespace evo::control
