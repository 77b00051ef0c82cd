// The CUDA engine: the population resident in one device allocation, every operator a
// kernel on one stream, and only GenerationStats reaching the host each generation (the step
// writes them to mapped pinned memory, where the host polls for them).
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "es/breed.hpp"
#include "es/distribution_engine.hpp"
#include "es/engine.hpp"
#include "es/host_state.hpp"
#include "es/replace.hpp"
#include "es/stats.hpp"
#include "evo/log.hpp"
#include "gpu/carver.hpp"
#include "gpu/check.cuh"
#include "gpu/launch_tuning.cuh"
#include "tasks/analytic.hpp"

namespace evo::es {
namespace {

constexpr int kDefaultBreedBlock = 256;
constexpr int kBreedCandidates[] = {32, 64, 128, 256, 512, 1024};
// fetch_stats polls for the step's report this long, then waits on the step's event
constexpr auto kPollTime = std::chrono::microseconds(200);

using gpu::Carver;

// Lays the view's arrays (and the sort scratch) out in `carver`.
void lay_out(const EsConstants& c, Carver& carver, PopulationView& v, void*& scratch, std::uint64_t scratch_bytes) {
  const PopulationSizes s = population_sizes(c);
  v.genes = carver.take<float>(s.genes);
  v.parent_slot = carver.take<std::int32_t>(s.parents);
  v.next_parent_slot = carver.take<std::int32_t>(s.parents);
  v.parent_fitness = carver.take<float>(s.parents);
  v.next_parent_fitness = carver.take<float>(s.parents);
  v.plan_a = carver.take<std::int32_t>(s.plan);
  v.plan_b = carver.take<std::int32_t>(s.plan);
  v.plan_cut = carver.take<std::int32_t>(s.plan);
  v.offspring_slot = carver.take<std::int32_t>(s.offspring);
  v.offspring_fitness = carver.take<float>(s.offspring);
  v.keys = carver.take<std::uint32_t>(s.pool);
  v.sorted_keys = carver.take<std::uint32_t>(s.pool);
  v.entries = carver.take<std::int32_t>(s.pool);
  v.sorted_entries = carver.take<std::int32_t>(s.pool);
  v.prefix = carver.take<std::uint64_t>(s.pool);
  v.counts = carver.take<std::int32_t>(s.pool);
  v.slot_used = carver.take<std::int32_t>(s.slots);
  v.champion = carver.take<Champion>(1);
  v.stats = carver.take<GenerationStats>(1);
  scratch = carver.take<char>(scratch_bytes);
}

class CudaEngine final : public Engine {
 public:
  CudaEngine(const JobModel& m, const EsConstants& c, const LaunchShape& shape, TaskEvaluator* evaluator)
      : m_(m), c_(c), shape_(shape), evaluator_(evaluator) {}

  ~CudaEngine() override {
    if (stream_) cudaStreamDestroy(stream_);
    if (arena_) cudaFree(arena_);
    if (h_report_) cudaFreeHost(h_report_);
    if (h_fitness_) cudaFreeHost(h_fitness_);
    if (h_rows_) cudaFreeHost(h_rows_);
    if (h_genes_) cudaFreeHost(h_genes_);
    if (start_) cudaEventDestroy(start_);
    if (stop_) cudaEventDestroy(stop_);
    if (stepped_) cudaEventDestroy(stepped_);
  }

  // Allocates the job's whole state once; refuses a job that does not fit.
  Status allocate() {
    int count = 0;
    if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
      return unavailable("backend = cuda, but no CUDA device is usable on this machine");
    }
    cudaDeviceProp prop{};
    EVO_CUDA_RETURN_IF_ERROR(cudaGetDeviceProperties(&prop, 0));
    device_name_ = prop.name;
    replace_.sort_scratch_bytes = replace_cuda_scratch_bytes(c_);
    Carver counter(nullptr);
    lay_out(c_, counter, view_, replace_.sort_scratch, replace_.sort_scratch_bytes);
    std::size_t free_bytes = 0;
    std::size_t total_bytes = 0;
    EVO_CUDA_RETURN_IF_ERROR(cudaMemGetInfo(&free_bytes, &total_bytes));
    if (counter.used() > free_bytes) {
      return resource_exhausted("the job needs " + std::to_string(counter.used()) + " bytes of device memory (" +
                                std::to_string(population_sizes(c_).genes * sizeof(float)) + " of them genomes); " +
                                device_name_ + " has " + std::to_string(free_bytes) + " free of " +
                                std::to_string(total_bytes));
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaMalloc(&arena_, counter.used()));
    Carver carver(arena_);
    lay_out(c_, carver, view_, replace_.sort_scratch, replace_.sort_scratch_bytes);
    state_bytes_ = static_cast<std::size_t>(static_cast<char*>(replace_.sort_scratch) - static_cast<char*>(arena_));
    EVO_RETURN_IF_ERROR(prepare_replace_cuda(c_, replace_));
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
    // each step reports its statistics here, where fetch_stats() polls for them
    EVO_CUDA_RETURN_IF_ERROR(cudaHostAlloc(&h_report_, sizeof(StepReport), cudaHostAllocMapped));
    *h_report_ = StepReport{};  // sequence 0: no step yet
    EVO_CUDA_RETURN_IF_ERROR(cudaEventCreateWithFlags(&stepped_, cudaEventDisableTiming));
    void* mapped_report = nullptr;
    EVO_CUDA_RETURN_IF_ERROR(cudaHostGetDevicePointer(&mapped_report, h_report_, 0));
    replace_.host_report = static_cast<StepReport*>(mapped_report);
    if (evaluator_ != nullptr) {
      // the evaluator's fitness, and for one that reads host memory the genomes and their rows
      const PopulationSizes s = population_sizes(c_);
      EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_fitness_, s.offspring * sizeof(float)));
      if (!evaluator_->reads_device_genomes()) {
        EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_rows_, s.offspring * sizeof(std::int32_t)));
        EVO_CUDA_RETURN_IF_ERROR(cudaMallocHost(&h_genes_, s.genes * sizeof(float)));
      }
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaEventCreate(&start_));
    EVO_CUDA_RETURN_IF_ERROR(cudaEventCreate(&stop_));
    // zeros, the step's scratch included (ReplaceCudaResources)
    EVO_CUDA_RETURN_IF_ERROR(cudaMemsetAsync(arena_, 0, counter.used(), stream_));
    const Champion none = no_champion();
    EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(view_.champion, &none, sizeof none, cudaMemcpyHostToDevice, stream_));
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(stream_));
    log_info("cuda engine: " + std::to_string(counter.used()) + " bytes on " + device_name_ + " for mu=" +
             std::to_string(c_.mu) + " lambda=" + std::to_string(c_.lambda) + " L=" + std::to_string(c_.length));
    return Status::ok();
  }

  const char* backend() const override { return "cuda"; }
  std::string device() const override { return device_name_; }
  LaunchShape launch_shape() const override { return shape_; }

  Expected<GenerationStats> start() override {
    EVO_RETURN_IF_ERROR(
        init_population_cuda(c_, view_, stream_, shape_.breed_block ? shape_.breed_block : kDefaultBreedBlock));
    EVO_RETURN_IF_ERROR(evaluate_rows(c_.mu, 0));
    EVO_RETURN_IF_ERROR(replace_cuda(c_, view_, replace_args(c_, 0), replace_, ++steps_, stream_));
    generation_ = 0;
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(stepped_, stream_));
    EVO_RETURN_IF_ERROR(breed(1));
    return fetch_stats();
  }

  Status evaluate() override { return evaluate_rows(c_.lambda, generation_ + 1); }

  Expected<GenerationStats> tell() override {
    EVO_RETURN_IF_ERROR(replace_cuda(c_, view_, replace_args(c_, static_cast<std::uint32_t>(generation_ + 1)), replace_,
                                     ++steps_, stream_));
    ++generation_;
    EVO_CUDA_RETURN_IF_ERROR(cudaEventRecord(stepped_, stream_));
    EVO_RETURN_IF_ERROR(breed(static_cast<std::uint32_t>(generation_ + 1)));
    return fetch_stats();
  }

  Expected<Snapshot> snapshot() override {
    HostState host(c_);
    const PopulationSizes s = population_sizes(c_);
    auto copy = [&](auto* dst, const auto* src, std::uint64_t count) {
      return gpu::cuda_status(cudaMemcpyAsync(dst, src, count * sizeof(*src), cudaMemcpyDeviceToHost, stream_),
                              "snapshot copy");
    };
    PopulationView& h = host.view;
    EVO_RETURN_IF_ERROR(copy(h.genes, view_.genes, s.genes));
    EVO_RETURN_IF_ERROR(copy(h.parent_slot, view_.parent_slot, s.parents));
    EVO_RETURN_IF_ERROR(copy(h.parent_fitness, view_.parent_fitness, s.parents));
    EVO_RETURN_IF_ERROR(copy(h.plan_a, view_.plan_a, s.plan));
    EVO_RETURN_IF_ERROR(copy(h.plan_b, view_.plan_b, s.plan));
    EVO_RETURN_IF_ERROR(copy(h.plan_cut, view_.plan_cut, s.plan));
    EVO_RETURN_IF_ERROR(copy(h.offspring_slot, view_.offspring_slot, s.offspring));
    EVO_RETURN_IF_ERROR(copy(h.offspring_fitness, view_.offspring_fitness, s.offspring));
    EVO_RETURN_IF_ERROR(copy(h.champion, view_.champion, 1));
    EVO_RETURN_IF_ERROR(copy(h.stats, view_.stats, 1));
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(stream_));
    return make_snapshot(c_, generation_, h);
  }

  Expected<ChampionCopy> champion() override {
    ChampionCopy out;
    const auto download = [&](void* to, const void* from, std::size_t bytes) -> Status {
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(to, from, bytes, cudaMemcpyDeviceToHost, stream_));
      return gpu::cuda_status(cudaStreamSynchronize(stream_), "champion copy");
    };
    EVO_RETURN_IF_ERROR(download(&out.champion, view_.champion, sizeof out.champion));
    if (out.champion.slot >= 0) {
      out.genes.resize(static_cast<std::size_t>(c_.length));
      EVO_RETURN_IF_ERROR(download(out.genes.data(),
                                   view_.genes + static_cast<std::size_t>(out.champion.slot) * c_.row_stride,
                                   c_.length * sizeof(float)));
    }
    return out;
  }

  Status restore(const Snapshot& s) override {
    EVO_RETURN_IF_ERROR(check_snapshot(c_, s));
    // a host image of the arena up to the sort scratch, laid out as on the device (the
    // scratch arrays are written before they are read, so zeros do for them)
    std::vector<char> image(state_bytes_, 0);
    Carver host_carver(image.data());
    PopulationView h{};
    void* host_scratch = nullptr;
    lay_out(c_, host_carver, h, host_scratch, replace_.sort_scratch_bytes);
    apply_snapshot(c_, s, h);
    EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(arena_, image.data(), image.size(), cudaMemcpyHostToDevice, stream_));
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(stream_));
    // the image puts each parent array in the first of its pair, wherever swaps had left it
    Carver carver(arena_);
    lay_out(c_, carver, view_, replace_.sort_scratch, replace_.sort_scratch_bytes);
    generation_ = s.generation;
    return Status::ok();
  }

 private:
  // Breeds generation g's offspring, first timing the block shapes if none is chosen yet (an
  // engine restored without start() has none). Breeding is idempotent, so timing it on the
  // real plan changes nothing.
  Status breed(std::uint32_t g) {
    if (shape_.breed_block == 0) {
      auto launch = [&](int block) { return breed_cuda(c_, view_, g, stream_, block); };
      EVO_RETURN_IF_ERROR(tune("breed block", kBreedCandidates, breed_cuda_max_block(), launch, shape_.breed_block));
    }
    return breed_cuda(c_, view_, g, stream_, shape_.breed_block);
  }

  Status evaluate_rows(int count, std::int64_t generation) {
    const tasks::GenomeBatch batch{view_.genes, c_.row_stride, c_.length, view_.offspring_slot, count};
    if (evaluator_ != nullptr) return evaluate_with(generation, batch);
    if (shape_.evaluate_warps == 0) {
      auto launch = [&](int warps) {
        return tasks::evaluate_analytic_cuda(m_.task, batch, view_.offspring_fitness, stream_, warps);
      };
      EVO_RETURN_IF_ERROR(tune("evaluate warps", tasks::kEvaluateWarpCandidates, tasks::kMaxEvaluateWarps, launch,
                               shape_.evaluate_warps));
    }
    return tasks::evaluate_analytic_cuda(m_.task, batch, view_.offspring_fitness, stream_, shape_.evaluate_warps);
  }

  // A robot task: the evaluator reads the genomes on the device, or host copies of them (then
  // the whole genome matrix and the rows cross the bus once per generation); the fitness comes
  // back from the host.
  Status evaluate_with(std::int64_t generation, const tasks::GenomeBatch& device_batch) {
    tasks::GenomeBatch batch = device_batch;
    if (!evaluator_->reads_device_genomes()) {
      const PopulationSizes s = population_sizes(c_);
      EVO_CUDA_RETURN_IF_ERROR(
          cudaMemcpyAsync(h_genes_, view_.genes, s.genes * sizeof(float), cudaMemcpyDeviceToHost, stream_));
      EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(h_rows_, view_.offspring_slot, batch.count * sizeof(std::int32_t),
                                               cudaMemcpyDeviceToHost, stream_));
      batch.genes = h_genes_;
      batch.rows = h_rows_;
    }
    // breeding is done before the evaluator reads the genomes
    EVO_CUDA_RETURN_IF_ERROR(cudaStreamSynchronize(stream_));
    EVO_RETURN_IF_ERROR(evaluator_->evaluate(generation, batch, h_fitness_));
    EVO_CUDA_RETURN_IF_ERROR(cudaMemcpyAsync(view_.offspring_fitness, h_fitness_, batch.count * sizeof(float),
                                             cudaMemcpyHostToDevice, stream_));
    return Status::ok();
  }

  // gpu::tune_launch on the engine's stream and events.
  template <std::size_t N, class Launch>
  Status tune(const char* what, const int (&candidates)[N], int largest, Launch launch, int& chosen) {
    return gpu::tune_launch(what, candidates, largest, launch, stream_, start_, stop_, chosen);
  }

  // The statistics of the step queued last, which it reports in mapped host memory (the breeding
  // queued after it may still run). A short step's report is polled for: waking from the step's
  // event costs 2 to 3 us a generation (docs/PERFORMANCE.md). After kPollTime the host waits on
  // the event instead, which also returns the error of a step that failed.
  Expected<GenerationStats> fetch_stats() {
    const auto start = std::chrono::steady_clock::now();
    for (int polls = 1;; ++polls) {
      if (const std::optional<GenerationStats> s = whole_report()) return *s;
      if (polls % 64 == 0 && std::chrono::steady_clock::now() - start > kPollTime) break;
    }
    EVO_CUDA_RETURN_IF_ERROR(cudaEventSynchronize(stepped_));
    if (const std::optional<GenerationStats> s = whole_report()) return *s;
    return internal_error("the CUDA step ended without a whole report of its statistics");
  }

  // The statistics in the mapped report if all of the last step's report has arrived.
  std::optional<GenerationStats> whole_report() const {
    StepReport r;
    const auto* from = reinterpret_cast<const volatile std::uint64_t*>(h_report_);
    auto* to = reinterpret_cast<std::uint64_t*>(&r);
    for (std::size_t i = 0; i < sizeof r / sizeof *to; ++i) to[i] = from[i];
    if (!is_report_of(r, steps_)) return std::nullopt;
    return reported_stats(r);
  }

  JobModel m_;
  EsConstants c_;
  LaunchShape shape_;
  std::string device_name_;
  PopulationView view_{};
  void* arena_ = nullptr;
  std::size_t state_bytes_ = 0;  // bytes of the arena before the sort scratch
  ReplaceCudaResources replace_;
  cudaStream_t stream_ = nullptr;
  cudaEvent_t start_ = nullptr;
  cudaEvent_t stop_ = nullptr;
  cudaEvent_t stepped_ = nullptr;   // recorded after each step
  StepReport* h_report_ = nullptr;  // mapped pinned: each step's statistics and number
  std::uint64_t steps_ = 0;         // steps queued: the number of the last
  TaskEvaluator* evaluator_;        // null: the analytic task
  float* h_fitness_ = nullptr;      // pinned [offspring], with an evaluator
  std::int32_t* h_rows_ = nullptr;  // pinned [offspring], with a host-memory evaluator
  float* h_genes_ = nullptr;        // pinned [genes], with a host-memory evaluator
  std::int64_t generation_ = 0;
};

}  // namespace

Expected<std::unique_ptr<Engine>> make_cuda_engine(const JobModel& m, const LaunchShape& shape,
                                                   TaskEvaluator* evaluator) {
  if (m.strategy != Strategy::kGa) return make_cuda_distribution_engine(m, shape, evaluator);
  auto engine = std::make_unique<CudaEngine>(m, es_constants(m), shape, evaluator);
  EVO_RETURN_IF_ERROR(engine->allocate());
  return std::unique_ptr<Engine>(std::move(engine));
}

bool cuda_device_available() {
  int count = 0;
  return cudaGetDeviceCount(&count) == cudaSuccess && count > 0;
}

std::string compiled_backends() { return "cpu, cuda"; }

}  // namespace evo::es
