// The GPU shard controller: device genomes and contexts; sensors, actions, tasks and the rows and
// fresh flags mapped from them in mapped pinned host memory, which the kernel reads and writes
// (all but the tasks); a stream per shard.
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
        launches_(static_cast<std::size_t>(shards)) {}

  ~CudaShardController() override {
    // nothing may still read the pinned buffers when they are freed
    for (cudaStream_t s : streams_)
      if (s) cudaStreamSynchronize(s);
    for (cudaStream_t s : streams_)
      if (s) cudaStreamDestroy(s);
    for (Launch& l : launches_) {
      if (l.start) cudaEventDestroy(l.start);
      if (l.done) cudaEventDestroy(l.done);
    }
    if (d_context_) cudaFree(d_context_);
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
    const std::size_t context_bytes = n * shape_.hidden * sizeof(float);
    std::size_t free_bytes = 0;
    std::size_t total_bytes = 0;
    EVO_CUDA_RETURN_IF_ERROR(cudaMemGetInfo(&free_bytes, &total_bytes));
    if (context_bytes > free_bytes) {
      return resource_exhausted("the GPU controllers need " + std::to_string(context_bytes) +
                                " bytes of device memory; " + std::to_string(free_bytes) + " are free of " +
                                std::to_string(total_bytes));
    }
    // only the context lives on the device; the kernel reads sensors, rows and fresh flags and
    // writes actions in mapped host memory, so that a launch is one kernel and no copies
    EVO_CUDA_RETURN_IF_ERROR(cudaMalloc(&d_context_, std::max<std::size_t>(context_bytes, 1)));
    const std::size_t sensor_bytes = n * shape_.inputs * sizeof(float);
    const std::size_t action_bytes = n * shape_.outputs * sizeof(float);
    const std::size_t row_bytes = n * sizeof(std::int32_t);
    const std::size_t task_bytes = n * sizeof(SlotTask);
    // one mapped pinned allocation: sensors, actions, rows, tasks, fresh flags (the float and
    // int32 arrays first, so that every array is aligned)
    EVO_CUDA_RETURN_IF_ERROR(
        cudaHostAlloc(&host_, sensor_bytes + action_bytes + row_bytes + task_bytes + n, cudaHostAllocMapped));
    char* h = static_cast<char*>(host_);
    h_sensors_ = reinterpret_cast<float*>(h);
    h_actions_ = reinterpret_cast<float*>(h + sensor_bytes);
    h_rows_ = reinterpret_cast<std::int32_t*>(h + sensor_bytes + action_bytes);
    h_tasks_ = reinterpret_cast<SlotTask*>(h + sensor_bytes + action_bytes + row_bytes);
    h_fresh_ = reinterpret_cast<std::uint8_t*>(h + sensor_bytes + action_bytes + row_bytes + task_bytes);
    void* mapped = nullptr;
    EVO_CUDA_RETURN_IF_ERROR(cudaHostGetDevicePointer(&mapped, host_, 0));
    mapped_offset_ = static_cast<char*>(mapped) - h;
    for (cudaStream_t& s : streams_) EVO_CUDA_RETURN_IF_ERROR(cudaStreamCreateWithFlags(&s, cudaStreamNonBlocking));
    // the done event is waited on: blocking, so that the waiting thread leaves its core to the physics
    for (Launch& l : launches_) {
      EVO_CUDA_RETURN_IF_ERROR(cudaEventCreate(&l.start));
      EVO_CUDA_RETURN_IF_ERROR(cudaEventCreateWithFlags(&l.done, cudaEventBlockingSync));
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
    for (Launch& l : launches_) l.pending = false;
    genes_ = g.genes;
    row_stride_ = g.row_stride;
    // the launches map slots to genome rows on the host
    robots_.trials = trials;
    robots_.genome_rows.resize(static_cast<std::size_t>(g.count));
    if (g.count > 0) {
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpy(robots_.genome_rows.data(), g.rows,
                                          robots_.genome_rows.size() * sizeof(std::int32_t), cudaMemcpyDeviceToHost));
    }
    return Status::ok();
  }

  Status launch(int shard, int first, int count) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, shard, first, count));
    Launch& l = launches_[static_cast<std::size_t>(shard)];
    l.pending = false;
    if (count == 0) return Status::ok();
    EVO_RETURN_IF_ERROR(robots_.map(h_tasks_, first, count, h_rows_, h_fresh_));
    cudaStream_t s = streams_[static_cast<std::size_t>(shard)];
    const auto S = static_cast<std::size_t>(shape_.inputs);
    const auto A = static_cast<std::size_t>(shape_.outputs);
    const auto H = static_cast<std::size_t>(shape_.hidden);
    const ElmanBatch b{shape_,
                       genes_,
                       row_stride_,
                       mapped(h_rows_ + first),
                       count,
                       mapped(h_sensors_ + first * S),
                       d_context_ + first * H,
                       mapped(h_actions_ + first * A),
                       mapped(h_fresh_ + first)};
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(l.start, s));
    EVO_RETURN_IF_ERROR(elman_step_cuda(b, s, warps_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(l.done, s));
    l.pending = true;
    return Status::ok();
  }

  Expected<bool> poll(int shard) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, shard, 0, 0));
    Launch& l = launches_[static_cast<std::size_t>(shard)];
    if (!l.pending) return true;
    const cudaError_t done = cudaEventQuery(l.done);
    if (done == cudaErrorNotReady) return false;
    EVO_RETURN_IF_ERROR(gpu::cuda_status(done, "shard controller step"));
    EVO_RETURN_IF_ERROR(finish(l));
    return true;
  }

  Status wait(int shard) override {
    EVO_RETURN_IF_ERROR(check_launch(*this, shard, 0, 0));
    Launch& l = launches_[static_cast<std::size_t>(shard)];
    if (!l.pending) return Status::ok();
    EVO_RETURN_IF_ERROR(gpu::cuda_status(cudaEventSynchronize(l.done), "shard controller step"));
    return finish(l);
  }

  double controller_seconds() const override {
    double sum = 0.0;
    for (const Launch& l : launches_) sum += l.seconds;
    return sum;
  }

 private:
  ElmanShape shape_;
  int capacity_;
  int warps_;
  std::vector<cudaStream_t> streams_;
  struct Launch {
    cudaEvent_t start = nullptr;  // recorded before the kernel
    cudaEvent_t done = nullptr;   // after it: the actions are in host memory
    bool pending = false;         // a launch not yet polled or waited to its end
    double seconds = 0.0;         // this shard's launches (shards finish on different threads)
  };
  std::vector<Launch> launches_;
  float* d_context_ = nullptr;
  void* host_ = nullptr;              // one mapped pinned allocation: sensors, actions, rows, tasks, fresh flags
  std::ptrdiff_t mapped_offset_ = 0;  // device address of host_ minus host_
  float* h_sensors_ = nullptr;
  float* h_actions_ = nullptr;
  std::int32_t* h_rows_ = nullptr;
  SlotTask* h_tasks_ = nullptr;
  std::uint8_t* h_fresh_ = nullptr;
  const float* genes_ = nullptr;
  std::int64_t row_stride_ = 0;
  RobotRows robots_;  // begin()'s, rows on the host

  // the device's address of a byte of host_
  template <class T>
  T* mapped(T* host) const {
    return reinterpret_cast<T*>(reinterpret_cast<char*>(host) + mapped_offset_);
  }

  // a launch has ended: its time joins the shard's
  Status finish(Launch& l) {
    l.pending = false;
    float ms = 0.0f;
    EVO_CUDA_RETURN_IF_ERROR(cudaEventElapsedTime(&ms, l.start, l.done));
    l.seconds += 1e-3 * ms;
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
