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

constexpr int kMaxWarps = 32;  // a block of 1024 threads: a wide network streams its weights with more loads in flight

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
    if (host_) cudaFreeHost(host_);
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
    const std::size_t row_bytes = n * sizeof(std::int32_t);
    const std::size_t bytes = sensor_bytes + action_bytes + context_bytes + row_bytes + n;
    std::size_t free_bytes = 0;
    std::size_t total_bytes = 0;
    EVO_CUDA_RETURN_IF_ERROR(cudaMemGetInfo(&free_bytes, &total_bytes));
    if (bytes > free_bytes) {
      return resource_exhausted("the GPU controllers need " + std::to_string(bytes) + " bytes of device memory; " +
                                std::to_string(free_bytes) + " are free of " + std::to_string(total_bytes));
    }
    // device and pinned host memory alike: sensors, actions, rows, fresh flags (then context on
    // the device, tasks on the host); the row array's offset keeps every array aligned
    EVO_CUDA_RETURN_IF_ERROR(cudaMalloc(&device_, bytes));
    char* p = static_cast<char*>(device_);
    d_sensors_ = reinterpret_cast<float*>(p);
    d_actions_ = reinterpret_cast<float*>(p + sensor_bytes);
    d_rows_ = reinterpret_cast<std::int32_t*>(p + sensor_bytes + action_bytes);
    d_context_ = reinterpret_cast<float*>(p + sensor_bytes + action_bytes + row_bytes);
    d_fresh_ = reinterpret_cast<std::uint8_t*>(p + sensor_bytes + action_bytes + row_bytes + context_bytes);
    const std::size_t task_bytes = n * sizeof(SlotTask);
    EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&host_, sensor_bytes + action_bytes + row_bytes + task_bytes + n));
    char* h = static_cast<char*>(host_);
    h_sensors_ = reinterpret_cast<float*>(h);
    h_actions_ = reinterpret_cast<float*>(h + sensor_bytes);
    h_rows_ = reinterpret_cast<std::int32_t*>(h + sensor_bytes + action_bytes);
    h_tasks_ = reinterpret_cast<SlotTask*>(h + sensor_bytes + action_bytes + row_bytes);
    h_fresh_ = reinterpret_cast<std::uint8_t*>(h + sensor_bytes + action_bytes + row_bytes + task_bytes);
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
  SlotTask* tasks() override { return h_tasks_; }

  Status begin(const tasks::GenomeBatch& g, int trials) override {
    EVO_RETURN_IF_ERROR(check_begin(*this, g, trials));
    // a shard left busy by a failed evaluation must not read the buffers the workers now fill
    for (cudaStream_t s : streams_) EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(s));
    for (SlotEvents& e : events_) e.pending = false;
    genes_ = g.genes;
    row_stride_ = g.row_stride;
    trials_ = trials;
    robots_ = g.count * trials;
    // the launches map slots to genome rows on the host
    genome_rows_.resize(static_cast<std::size_t>(g.count));
    if (g.count > 0) {
      EVO_CUDA_RETURN_IF_ERROR(
          cudaMemcpy(genome_rows_.data(), g.rows, genome_rows_.size() * sizeof(std::int32_t), cudaMemcpyDeviceToHost));
    }
    return Status::ok();
  }

  Status launch(int shard, int first, int count) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, shard, first, count));
    SlotEvents& ev = events_[static_cast<std::size_t>(shard)];
    ev.pending = false;
    if (count == 0) return Status::ok();
    EVO_RETURN_IF_ERROR(map_tasks(h_tasks_, first, count, genome_rows_.data(), trials_, robots_, h_rows_, h_fresh_));
    cudaStream_t s = streams_[static_cast<std::size_t>(shard)];
    const auto S = static_cast<std::size_t>(shape_.inputs);
    const auto A = static_cast<std::size_t>(shape_.outputs);
    const auto H = static_cast<std::size_t>(shape_.hidden);
    const auto n = static_cast<std::size_t>(count);
    // marks: start, inputs on the device, actions computed, actions on the host
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[0], s));
    if (S > 0) {
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(d_sensors_ + first * S, h_sensors_ + first * S, n * S * sizeof(float),
                                               cudaMemcpyHostToDevice, s));
    }
    EVO_CUDA_RETURN_IF_ERROR(
        cudaMemcpyAsync(d_rows_ + first, h_rows_ + first, n * sizeof(std::int32_t), cudaMemcpyHostToDevice, s));
    EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(d_fresh_ + first, h_fresh_ + first, n, cudaMemcpyHostToDevice, s));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[1], s));
    const ElmanBatch b{shape_,
                       genes_,
                       row_stride_,
                       d_rows_ + first,
                       count,
                       d_sensors_ + first * S,
                       d_context_ + first * H,
                       d_actions_ + first * A,
                       d_fresh_ + first};
    EVO_RETURN_IF_ERROR(elman_step_cuda(b, s, warps_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[2], s));
    if (A > 0) {
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(h_actions_ + first * A, d_actions_ + first * A, n * A * sizeof(float),
                                               cudaMemcpyDeviceToHost, s));
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ev.marks[3], s));
    ev.pending = true;
    return Status::ok();
  }

  Expected<bool> poll(int shard) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, shard, 0, 0));
    SlotEvents& ev = events_[static_cast<std::size_t>(shard)];
    if (!ev.pending) return true;
    const cudaError_t done = cudaEventQuery(ev.marks[3]);
    if (done == cudaErrorNotReady) return false;
    EVO_RETURN_IF_ERROR(gpu::cuda_status(done, "shard controller step"));
    EVO_RETURN_IF_ERROR(finish(ev));
    return true;
  }

  Status wait(int shard) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, shard, 0, 0));
    SlotEvents& ev = events_[static_cast<std::size_t>(shard)];
    if (!ev.pending) return Status::ok();
    EVO_RETURN_IF_ERROR(gpu::cuda_status(cudaEventSynchronize(ev.marks[3]), "shard controller step"));
    return finish(ev);
  }

  ControllerTimes times() const override {
    ControllerTimes sum;
    for (const SlotEvents& e : events_) {
      sum.controller_seconds += e.times.controller_seconds;
      sum.transfer_seconds += e.times.transfer_seconds;
    }
    return sum;
  }

 private:
  ElmanShape shape_;
  int capacity_;
  int warps_;
  std::vector<cudaStream_t> streams_;
  struct SlotEvents {
    cudaEvent_t marks[4] = {};  // see launch()
    bool pending = false;       // a launch not yet polled or waited to its end
    ControllerTimes times;      // this shard's launches (shards finish on different threads)
  };
  std::vector<SlotEvents> events_;
  void* device_ = nullptr;  // one allocation: sensors, actions, rows, context, fresh flags
  float* d_sensors_ = nullptr;
  float* d_actions_ = nullptr;
  std::int32_t* d_rows_ = nullptr;
  float* d_context_ = nullptr;
  std::uint8_t* d_fresh_ = nullptr;
  void* host_ = nullptr;  // one pinned allocation: sensors, actions, rows, tasks, fresh flags
  float* h_sensors_ = nullptr;
  float* h_actions_ = nullptr;
  std::int32_t* h_rows_ = nullptr;
  SlotTask* h_tasks_ = nullptr;
  std::uint8_t* h_fresh_ = nullptr;
  const float* genes_ = nullptr;
  std::int64_t row_stride_ = 0;
  std::vector<std::int32_t> genome_rows_;  // begin()'s rows, on the host
  int trials_ = 1;
  int robots_ = 0;

  // a launch has ended: its marks' times join the shard's
  Status finish(SlotEvents& ev) {
    ev.pending = false;
    float ms[3] = {};
    for (int k = 0; k < 3; ++k) {
      EVO_CUDA_RETURN_IF_ERROR(cudaEventElapsedTime(&ms[k], ev.marks[k], ev.marks[k + 1]));
    }
    ev.times.transfer_seconds += 1e-3 * (ms[0] + ms[2]);
    ev.times.controller_seconds += 1e-3 * ms[1];
    return Status::ok();
  }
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
