// The engine's backend choice, the snapshot, and the CPU engine.
#include "es/engine.hpp"

#include <unistd.h>

#include <algorithm>
#include <utility>

#include "es/breed.hpp"
#include "es/host_state.hpp"
#include "es/replace.hpp"
#include "es/stats.hpp"
#include "evo/parallel.hpp"
#include "tasks/analytic.hpp"

namespace evo::es {

Expected<GenerationStats> Engine::step() {
  EVO_RETURN_IF_ERROR(ask());
  EVO_RETURN_IF_ERROR(evaluate());
  return tell();
}

std::uint64_t state_bytes(const EsConstants& c) {
  const PopulationSizes s = population_sizes(c);
  return s.genes * sizeof(float) + s.parents * 2 * (sizeof(std::int32_t) + sizeof(float)) +
         s.plan * 3 * sizeof(std::int32_t) + s.offspring * (sizeof(std::int32_t) + sizeof(float)) +
         s.pool *
             (2 * sizeof(std::uint32_t) + 2 * sizeof(std::int32_t) + sizeof(std::uint64_t) + sizeof(std::int32_t)) +
         s.slots * sizeof(std::int32_t) + sizeof(Champion) + sizeof(GenerationStats);
}

Snapshot make_snapshot(const EsConstants& c, std::int64_t generation, const PopulationView& host) {
  Snapshot s;
  s.generation = generation;
  const auto row = [&](int slot) { return host.genes + static_cast<std::size_t>(slot) * c.row_stride; };
  s.parent_slot.assign(host.parent_slot, host.parent_slot + c.mu);
  s.parent_fitness.assign(host.parent_fitness, host.parent_fitness + c.mu);
  for (int i = 0; i < c.mu; ++i)
    s.parent_genes.insert(s.parent_genes.end(), row(host.parent_slot[i]), row(host.parent_slot[i]) + c.length);
  s.plan_a.assign(host.plan_a, host.plan_a + c.lambda);
  s.plan_b.assign(host.plan_b, host.plan_b + c.lambda);
  s.plan_cut.assign(host.plan_cut, host.plan_cut + c.lambda);
  s.offspring_slot.assign(host.offspring_slot, host.offspring_slot + c.lambda);
  s.offspring_fitness.assign(host.offspring_fitness, host.offspring_fitness + c.lambda);
  for (int j = 0; j < c.lambda; ++j) {
    s.offspring_genes.insert(s.offspring_genes.end(), row(host.offspring_slot[j]),
                             row(host.offspring_slot[j]) + c.length);
  }
  s.champion = *host.champion;
  if (s.champion.slot >= 0) s.champion_genes.assign(row(s.champion.slot), row(s.champion.slot) + c.length);
  s.stats = *host.stats;
  return s;
}

namespace {

std::uint64_t host_memory_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page = sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : 0;
}

// The reference backend: every operator's _ref function on host memory.
class CpuEngine final : public Engine {
 public:
  CpuEngine(const JobModel& m, const EsConstants& c, HostEvaluator* evaluator)
      : m_(m), c_(c), state_(c), threads_(resolve_threads(m.threads)), evaluator_(evaluator) {}

  const char* backend() const override { return "cpu"; }
  std::string device() const override { return "host, " + std::to_string(threads_) + " threads"; }
  LaunchShape launch_shape() const override { return {}; }

  Expected<GenerationStats> start() override {
    init_population_ref(c_, state_.view, threads_);
    EVO_RETURN_IF_ERROR(evaluate_rows(c_.mu));
    replace_ref(c_, state_.view, replace_args(c_, 0));
    generation_ = 0;
    return state_.stats;
  }

  Status ask() override {
    breed_ref(c_, state_.view, static_cast<std::uint32_t>(generation_ + 1), threads_);
    return Status::ok();
  }

  Status evaluate() override { return evaluate_rows(c_.lambda); }

  Expected<GenerationStats> tell() override {
    ++generation_;
    replace_ref(c_, state_.view, replace_args(c_, static_cast<std::uint32_t>(generation_)));
    return state_.stats;
  }

  Expected<Snapshot> snapshot() override { return make_snapshot(c_, generation_, state_.view); }

 private:
  Status evaluate_rows(int count) {
    const tasks::GenomeBatch batch{state_.view.genes, c_.row_stride, c_.length, state_.view.offspring_slot, count};
    if (evaluator_) return evaluator_->evaluate(batch, state_.view.offspring_fitness);
    tasks::evaluate_analytic_ref(m_.task, batch, state_.view.offspring_fitness, threads_);
    return Status::ok();
  }

  JobModel m_;
  EsConstants c_;
  HostState state_;
  int threads_;
  HostEvaluator* evaluator_;  // null: the analytic task
  std::int64_t generation_ = 0;
};

}  // namespace

Expected<std::unique_ptr<Engine>> make_cpu_engine(const JobModel& m, HostEvaluator* evaluator) {
  const EsConstants c = es_constants(m);
  const std::uint64_t need = state_bytes(c);
  const std::uint64_t have = host_memory_bytes();
  if (need > have / 2) {
    return resource_exhausted("the job needs " + std::to_string(need) + " bytes of host memory for its population (" +
                              std::to_string(population_sizes(c).genes * sizeof(float)) +
                              " of them genomes); the CPU backend allows half of the machine's " +
                              std::to_string(have) + " bytes");
  }
  return std::unique_ptr<Engine>(new CpuEngine(m, c, evaluator));
}

Expected<std::unique_ptr<Engine>> make_engine(const JobModel& m, const LaunchShape& shape, HostEvaluator* evaluator) {
  if (m.kind == TaskKind::kWalk) {
    if (evaluator == nullptr) {
      return Status{StatusCode::kFailedPrecondition, "the walk task needs a physics evaluator (server/sim)"};
    }
    if (m.backend == Backend::kCuda) {
      return unavailable(
          "backend = cuda is not available for task = walk in this version: its batched GPU controller loop is "
          "still to come; use backend = cpu or auto");
    }
    return make_cpu_engine(m, evaluator);
  }
  switch (m.backend) {
    case Backend::kCpu:
      return make_cpu_engine(m, nullptr);
    case Backend::kCuda:
      return make_cuda_engine(m, shape);
    case Backend::kAuto:
      return cuda_device_available() ? make_cuda_engine(m, shape) : make_cpu_engine(m, nullptr);
  }
  return invalid_argument("backend is not one of auto, cpu, cuda");
}

}  // namespace evo::es
