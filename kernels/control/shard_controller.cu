// The GPU shard controller: device genomes, pinned sensor and action buffers, a stream per slot.
#include <cuda_runtime.h>

#include <algorithm>
#include <string>
#include <vector>

#include "control/elman.hpp"
#include "control/shard_controller.hpp"
#include "control/shard_controller_checks.hpp"
#include "gpu/check.cuh"

namespace evo::control {
namespace {

constexpr int kMaxWarps = 8;

__global__ void expand_rows_kernel(const std::int32_t* genome_rows, int trials, int robots, std::int32_t* robot_rows) {
  const int r = static_cast<int>(blockIdx.x * blockDim.x + threadIdx.x);
  if (r < robots) robot_rows[r] = genome_rows[r / trials];
}

class CudaShardController final : public ShardController {
 public:
  CudaShardController(const ElmanShape& shape, int capacity, int shards)
      : shape_(shape),
        capacity_(capacity),
        // a warp per 32 neurons of the wider layer, so that small networks keep their warps busy
        warps_(std::clamp((std::max(shape.hidden, shape.outputs) + 31) / 32, 1, kMaxWarps)),
        streams_(static_cast<std::size_t>(shards), nullptr),
        events_(static_cast<std::size_t>(shards)) {}

  ~CudaShardController() override {
    // nothing may still read the pinned buffers when they are freed
    for (cudaStream_t s : streams_)
      if (s) cudaStreamSynchronize(s);
    for (cudaStream_t s : streams_)
      if (s) cudaStreamDestroy(s);
    for (SlotEvents& e : events_)
      for (cudaEvent_t ev : e.marks)
        if (ev) cudaEventDestroy(ev);
    if (device_) cudaFree(device_);
    if (h_sensors_) cudaFreeHost(h_sensors_);
    if (h_actions_) cudaFreeHost(h_actions_);
  }

  Status allocate() {
    if (shape_.hidden_row() > kMaxCudaHiddenRow) {
      return invalid_argument("controller inputs + hidden + 1 = " + std::to_string(shape_.hidden_row()) +
                              " is out of range for the CUDA controller: must be at most " +
                              std::to_string(kMaxCudaHiddenRow));
    }
    int devices = 0;
    if (cudaGetDeviceCount(&devices) != cudaSuccess || devices == 0) {
      return unavailable("walk.placement = gpu, but no CUDA device is usable on this machine");
    }
    const auto n = static_cast<std::size_t>(capacity_);
    const std::size_t sensor_bytes = n * shape_.inputs * sizeof(float);
    const std::size_t action_bytes = n * shape_.outputs * sizeof(float);
    const std::size_t context_bytes = n * shape_.hidden * sizeof(float);
    const std::size_t bytes = sensor_bytes + action_bytes + context_bytes + n * sizeof(std::int32_t);
    std::size_t free_bytes = 0;
    std::size_t total_bytes = 0;
    EVO_CUDA_RETURN_IF_ERROR(cudaMemGetInfo(&free_bytes, &total_bytes));
    if (bytes > free_bytes) {
      return resource_exhausted("the GPU controllers need " + std::to_string(bytes) + " bytes of device memory; " +
                                std::to_string(free_bytes) + " are free of " + std::to_string(total_bytes));
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaMalloc(&device_, bytes));
    char* p = static_cast<char*>(device_);
    d_sensors_ = reinterpret_cast<float*>(p);
    d_actions_ = reinterpret_cast<float*>(p + sensor_bytes);
    d_context_ = reinterpret_cast<float*>(p + sensor_bytes + action_bytes);
    d_rows_ = reinterpret_cast<std::int32_t*>(p + sensor_bytes + action_bytes + context_bytes);
    EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_sensors_, std::max<std::size_t>(sensor_bytes, 1)));
    EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_actions_, std::max<std::size_t>(action_bytes, 1)));
    for (cudaStream_t& s : streams_) EVO_CUDA_RETURN_IF_ERROR(cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking));
    // the last mark is waited on: blocking, so that the waiting thread leaves its core to the physics
    for (SlotEvents& e : events_) {
      for (int k = 0; k < 3; ++k) EVO_CUDA_RETURN_IF_ERROR(cudaEventCreate(&e.marks[k]));
      EVO_CUDA_RETURN_IF_ERROR(cudaEventCreateWithFlags(&e.marks[3], cudaEventBlockingSync));
    }
    return Status::ok();
  }

  const ElmanShape& shape() const override { return shape_; }
  int capacity() const override { return capacity_; }
  int shards() const override { return static_cast<int>(streams_.size()); }
  float* sensors() override { return h_sensors_; }
  float* actions() override { return h_actions_; }

  Status begin(const tasks::GenomeBatch& g, int trials) override {
    EVO_RETURN_IF_ERROR(check_begin(*this, g, trials));
    // a slot left busy by a failed evaluation must not read the buffers the workers now fill
    for (cudaStream_t s : streams_) EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(s));
    genes_ = g.genes;
    row_stride_ = g.row_stride;
    robots_ = g.count * trials;
    if (robots_ == 0) return Status::ok();
    constexpr int kBlock = 256;
    expand_rows_kernel<<<(robots_ + kBlock - 1) / kBlock, kBlock, 0, streams_[0]>>>(g.rows, trials, robots_, d_rows_);
    EVO_RETURN_IF_ERROR(gpu::launch_status("expand_rows_kernel"));
    // every slot's launches read the rows
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(streams_[0]));
    return Status::ok();
  }

  Status launch(int shard, int first, int count, bool reset) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, robots_, shard, first, count));
    SlotEvents& ev = events_[static_cast<std::size_t>(shard)];
    ev.pending = false;
    if (count == 0) return Status::ok();
    cudaStream_t s = streams_[static_cast<std::size_t>(shard)];
    const auto S = static_cast<std::size_t>(shape_.inputs);
    const auto A = static_cast<std::size_t>(shape_.outputs);
    const auto H = static_cast<std::size_t>(shape_.hidden);
    float* context = d_context_ + first * H;
    // marks: start, inputs on the device, actions computed, actions on the host
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[0], s));
    if (reset && H > 0) EVO_CUDA_RETURN_IF_ERROR(cudaMemsetAsync(context, 0, count * H * sizeof(float), s));
    if (S > 0) {
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(d_sensors_ + first * S, h_sensors_ + first * S,
                                               count * S * sizeof(float), cudaMemcpyHostToDevice, s));
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[1], s));
    const ElmanBatch b{shape_,  genes_, row_stride_, d_rows_ + first, count, d_sensors_ + first * S,
                       context, d_actions_ + first * A};
    EVO_RETURN_IF_ERROR(elman_step_cuda(b, s, warps_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[2], s));
    if (A > 0) {
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(h_actions_ + first * A, d_actions_ + first * A,
                                               count * A * sizeof(float), cudaMemcpyDeviceToHost, s));
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[3], s));
    ev.pending = true;
    return Status::ok();
  }

  Status wait(int shard) override {
    if (shard < 0 || shard >= shards()) return check_launch(*this, robots_, shard, 0, 0);
    SlotEvents& ev = events_[static_cast<std::size_t>(shard)];
    if (!ev.pending) {
      return gpu::cuda_status(cudaStreamSynchronize(streams_[static_cast<std::size_t>(shard)]),
                              "shard controller step");
    }
    EVO_RETURN_IF_ERROR(gpu::cuda_status(cudaEventSynchronize(ev.marks[3]), "shard controller step"));
    ev.pending = false;
    float ms[3] = {};
    for (int k = 0; k < 3; ++k) {
      EVO_CUDA_RETURN_IF_ERROR(cudaEventElapsedTime(&ms[k], ev.marks[k], ev.marks[k + 1]));
    }
    times_.transfer_seconds += 1e-3 * (ms[0] + ms[2]);
    times_.controller_seconds += 1e-3 * ms[1];
    return Status::ok();
  }

  ControllerTimes times() const override { return times_; }

 private:
  ElmanShape shape_;
  int capacity_;
  int warps_;
  std::vector<cudaStream_t> streams_;
  struct SlotEvents {
    cudaEvent_t marks[4] = {};  // see launch()
    bool pending = false;       // a launch not yet waited for
  };
  std::vector<SlotEvents> events_;
  ControllerTimes times_;
  void* device_ = nullptr;  // one allocation: sensors, actions, context, robot rows
  float* d_sensors_ = nullptr;
  float* d_actions_ = nullptr;
  float* d_context_ = nullptr;
  std::int32_t* d_rows_ = nullptr;
  float* h_sensors_ = nullptr;  // pinned
  float* h_actions_ = nullptr;  // pinned
  const float* genes_ = nullptr;
  std::int64_t row_stride_ = 0;
  int robots_ = 0;
};

}  // namespace

Expected<std::unique_ptr<ShardController>> make_cuda_shard_controller(const ElmanShape& shape, int capacity,
                                                                      int shards) {
  EVO_RETURN_IF_ERROR(check_shard_controller(shape, capacity, shards));
  auto c = std::make_unique<CudaShardController>(shape, capacity, shards);
  EVO_RETURN_IF_ERROR(c->allocate());
  return std::unique_ptr<ShardController>(std::move(c));
}

}  // namespace evo::control
