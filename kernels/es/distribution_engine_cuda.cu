// The distribution strategies' CUDA engine: the state in one device allocation laid out as the CPU engine's
// (lay_out_distribution), every step a kernel on one stream, and only GenerationStats reaching the host each
// generation; the update and the next samples run while the host reads them.
#include <cuda_runtime.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "es/distribution_engine.hpp"
#include "es/openai_es.hpp"
#include "es/pgpe.hpp"
#include "es/snapshot_check.hpp"
#include "evo/log.hpp"
#include "gpu/check.cuh"
#include "gpu/device_info.hpp"
#include "gpu/launch_tuning.cuh"
#include "tasks/analytic.hpp"

namespace evo::es {
namespace {

class CudaDistributionEngine final : public Engine {
 public:
  CudaDistributionEngine(const JobModel& m, const LaunchShape& shape, TaskEvaluator* evaluator)
      : m_(m), c_(distribution_constants(m)), shape_(shape), evaluator_(evaluator) {}

  ~CudaDistributionEngine() override {
    if (stream_) cudaStreamDestroy(stream_);
    if (arena_) cudaFree(arena_);
    for (void* pinned : {static_cast<void*>(h_stats_), static_cast<void*>(h_rows_), static_cast<void*>(h_fitness_),
                         static_cast<void*>(h_genes_)}) {
      if (pinned) cudaFreeHost(pinned);
    }
    for (cudaEvent_t e : {start_, stop_, ranked_}) {
      if (e) cudaEventDestroy(e);
    }
  }

  // Allocates the job's whole state once; refuses a job that does not fit.
  Status allocate() {
    const std::optional<gpu::DeviceInfo> info = gpu::cuda_device_info();
    if (!info) return unavailable("backend = cuda, but no CUDA device is usable on this machine");
    device_name_ = info->name;
    const std::uint64_t state = distribution_state_bytes(c_);
    sort_bytes_ = rank_cuda_scratch_bytes(c_);
    if (state + sort_bytes_ > info->free_bytes) {
      const std::uint64_t genomes = static_cast<std::uint64_t>(c_.rows) * c_.row_stride * sizeof(float);
      return resource_exhausted("the job needs " + std::to_string(state + sort_bytes_) + " bytes of device memory (" +
                                std::to_string(genomes) + " of them genomes); " + device_name_ + " has " +
                                std::to_string(info->free_bytes) + " free of " + std::to_string(info->total_bytes));
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaMalloc(&arena_, state + sort_bytes_));
    gpu::Carver carver(arena_);
    lay_out_distribution(c_, carver, view_);
    sort_scratch_ = carver.take<char>(sort_bytes_);
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventCreate(&start_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventCreate(&stop_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventCreateWithFlags(&ranked_, cudaEventDisableTiming));
    EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_stats_, sizeof(GenerationStats)));

    // the rows the evaluation reads, 0 .. M, in device memory and (for an evaluator that reads host memory) pinned
    const auto evaluated = static_cast<std::size_t>(c_.samples) + 1;
    EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_rows_, evaluated * sizeof(std::int32_t)));
    for (std::size_t r = 0; r < evaluated; ++r) h_rows_[r] = static_cast<std::int32_t>(r);
    EVO_CUDA_RETURN_IF_ERROR(cudaMemsetAsync(arena_, 0, state + sort_bytes_, stream_));
    EVO_CUDA_RETURN_IF_ERROR(
        cudaMemcpyAsync(view_.rows, h_rows_, evaluated * sizeof(std::int32_t), cudaMemcpyHostToDevice, stream_));
    if (evaluator_ != nullptr) {
      EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_fitness_, evaluated * sizeof(float)));
      if (!evaluator_->reads_device_genomes()) {
        EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_genes_, evaluated * c_.row_stride * sizeof(float)));
      }
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(stream_));
    log_info(std::string("cuda engine: ") + strategy_name(c_.strategy) + ", " + std::to_string(state + sort_bytes_) +
             " bytes on " + device_name_ + " for " + std::to_string(c_.samples) +
             " samples of L=" + std::to_string(c_.length));
    return Status::ok();
  }

  const char* backend() const override { return "cuda"; }
  std::string device() const override { return device_name_; }
  LaunchShape launch_shape() const override { return shape_; }

  Expected<GenerationStats> start() override {
    EVO_RETURN_IF_ERROR(init_distribution_cuda(c_, es_constants(m_), view_, stream_));
    generation_ = 0;
    EVO_RETURN_IF_ERROR(sample_cuda(c_, view_, 0, stream_));
    EVO_RETURN_IF_ERROR(evaluate_rows(0));
    return update();
  }

  Status evaluate() override { return evaluate_rows(generation_ + 1); }

  Expected<GenerationStats> tell() override {
    ++generation_;
    return update();
  }

  Expected<Snapshot> snapshot() override {
    Snapshot s;
    s.strategy = c_.strategy;
    s.generation = generation_;
    EVO_RETURN_IF_ERROR(for_each_state_array(s, view_, [&](std::vector<float>& to, const float* from) {
      to.resize(static_cast<std::size_t>(c_.length));
      return download(to.data(), from, to.size() * sizeof(float));
    }));
    EVO_RETURN_IF_ERROR(download(&s.champion, view_.champion, sizeof s.champion));
    EVO_RETURN_IF_ERROR(download(&s.stats, view_.stats, sizeof s.stats));
    if (s.champion.slot >= 0) {
      s.champion_genes.resize(static_cast<std::size_t>(c_.length));
      EVO_RETURN_IF_ERROR(
          download(s.champion_genes.data(), row_of(c_, view_, champion_row(c_)), c_.length * sizeof(float)));
    }
    return s;
  }

  Expected<ChampionCopy> champion() override {
    ChampionCopy out;
    EVO_RETURN_IF_ERROR(download(&out.champion, view_.champion, sizeof out.champion));
    if (out.champion.slot >= 0) {
      out.genes.resize(static_cast<std::size_t>(c_.length));
      EVO_RETURN_IF_ERROR(download(out.genes.data(), row_of(c_, view_, champion_row(c_)), c_.length * sizeof(float)));
    }
    return out;
  }

  Status restore(const Snapshot& s) override {
    EVO_RETURN_IF_ERROR(check_distribution_snapshot(c_, s));
    EVO_RETURN_IF_ERROR(for_each_state_array(s, view_, [&](const std::vector<float>& from, float* to) {
      return upload(to, from.data(), from.size() * sizeof(float));
    }));
    EVO_RETURN_IF_ERROR(upload(view_.champion, &s.champion, sizeof s.champion));
    EVO_RETURN_IF_ERROR(upload(view_.stats, &s.stats, sizeof s.stats));
    if (!s.champion_genes.empty()) {
      EVO_RETURN_IF_ERROR(upload(row_of(c_, view_, champion_row(c_)), s.champion_genes.data(),
                                 s.champion_genes.size() * sizeof(float)));
    }
    generation_ = s.generation;
    return sample_cuda(c_, view_, static_cast<std::uint32_t>(generation_ + 1), stream_);
  }

 private:
  // Rows 0 .. M of generation g on the task.
  Status evaluate_rows(std::int64_t g) {
    const tasks::GenomeBatch on_device{view_.genes, c_.row_stride, c_.length, view_.rows, c_.samples + 1};
    if (evaluator_ == nullptr) return evaluate_analytic(on_device);
    tasks::GenomeBatch batch = on_device;
    if (!evaluator_->reads_device_genomes()) {
      // rows 0 .. M lie together at the start of the matrix: one copy
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(h_genes_, view_.genes,
                                               static_cast<std::size_t>(batch.count) * c_.row_stride * sizeof(float),
                                               cudaMemcpyDeviceToHost, stream_));
      batch.genes = h_genes_;
      batch.rows = h_rows_;
    }
    // the samples are drawn before the evaluator reads them
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(stream_));
    EVO_RETURN_IF_ERROR(evaluator_->evaluate(g, batch, h_fitness_));
    return gpu::cuda_status(
        cudaMemcpyAsync(view_.fitness, h_fitness_, batch.count * sizeof(float), cudaMemcpyHostToDevice, stream_),
        "fitness upload");
  }

  // The end of generation generation_: ranking, champion and statistics, whose copy to the host is waited for;
  // the distribution's update and the next generation's samples are queued behind it.
  Expected<GenerationStats> update() {
    const auto g = static_cast<std::uint32_t>(generation_);
    EVO_RETURN_IF_ERROR(rank_cuda(c_, view_, g, sort_scratch_, sort_bytes_, stream_));
    EVO_CUDA_RETURN_IF_ERROR(
        cudaMemcpyAsync(h_stats_, view_.stats, sizeof(GenerationStats), cudaMemcpyDeviceToHost, stream_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(ranked_, stream_));
    if (c_.strategy == Strategy::kOpenAiEs) {
      EVO_RETURN_IF_ERROR(openai_update_cuda(c_, view_, g, stream_));
    } else {
      EVO_RETURN_IF_ERROR(pgpe_update_cuda(c_, view_, g, stream_));
    }
    EVO_RETURN_IF_ERROR(sample_cuda(c_, view_, g + 1, stream_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventSynchronize(ranked_));
    return *h_stats_;
  }

  // The analytic task on the device, its block shape timed once if none is chosen (evaluating is idempotent).
  Status evaluate_analytic(const tasks::GenomeBatch& batch) {
    auto launch = [&](int warps) {
      return tasks::evaluate_analytic_cuda(m_.task, batch, view_.fitness, stream_, warps);
    };
    if (shape_.evaluate_warps == 0) {
      EVO_RETURN_IF_ERROR(gpu::tune_launch("evaluate warps", tasks::kEvaluateWarpCandidates, tasks::kMaxEvaluateWarps,
                                           launch, stream_, start_, stop_, shape_.evaluate_warps));
    }
    return launch(shape_.evaluate_warps);
  }

  // Synchronous copies between host and device memory on the engine's stream.
  Status download(void* to, const void* from, std::size_t bytes) {
    EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(to, from, bytes, cudaMemcpyDeviceToHost, stream_));
    return gpu::cuda_status(cudaStreamSynchronize(stream_), "snapshot download");
  }
  Status upload(void* to, const void* from, std::size_t bytes) {
    EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(to, from, bytes, cudaMemcpyHostToDevice, stream_));
    return gpu::cuda_status(cudaStreamSynchronize(stream_), "restore upload");
  }

  JobModel m_;
  DistributionConstants c_;
  LaunchShape shape_;
  TaskEvaluator* evaluator_;  // null: the analytic task
  std::string device_name_;
  DistributionView view_{};
  void* arena_ = nullptr;
  void* sort_scratch_ = nullptr;  // CUB's, after the state in the arena
  std::uint64_t sort_bytes_ = 0;
  cudaStream_t stream_ = nullptr;
  cudaEvent_t start_ = nullptr;         // launch tuning
  cudaEvent_t stop_ = nullptr;          // launch tuning
  cudaEvent_t ranked_ = nullptr;        // recorded after the statistics' copy to h_stats_
  GenerationStats* h_stats_ = nullptr;  // pinned
  std::int32_t* h_rows_ = nullptr;      // pinned [M + 1] 0 .. M
  float* h_fitness_ = nullptr;          // pinned [M + 1], with an evaluator
  float* h_genes_ = nullptr;            // pinned [(M + 1) x row_stride], with a host-memory evaluator
  std::int64_t generation_ = 0;
};

}  // namespace

Expected<std::unique_ptr<Engine>> make_cuda_distribution_engine(const JobModel& m, const LaunchShape& shape,
                                                                TaskEvaluator* evaluator) {
  auto engine = std::make_unique<CudaDistributionEngine>(m, shape, evaluator);
  EVO_RETURN_IF_ERROR(engine->allocate());
  return std::unique_ptr<Engine>(std::move(engine));
}

}  // namespace evo::es
