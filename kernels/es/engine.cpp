// The engine's backend choice, the snapshot, and the CPU engine.
#include "es/engine.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "es/breed.hpp"
#include "es/distribution_engine.hpp"
#include "es/host_state.hpp"
#include "es/replace.hpp"
#include "es/select.hpp"
#include "es/snapshot_check.hpp"
#include "es/stats.hpp"
#include "evo/parallel.hpp"
#include "tasks/analytic.hpp"

namespace evo::es {

Expected<GenerationStats> Engine::step() {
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

  // the rows nobody holds, so that a restored engine has every row as it was
  std::vector<char> held(static_cast<std::size_t>(c.slots), 0);
  for (int i = 0; i < c.mu; ++i) held[host.parent_slot[i]] = 1;
  for (int j = 0; j < c.lambda; ++j) held[host.offspring_slot[j]] = 1;
  if (s.champion.slot >= 0) held[s.champion.slot] = 1;
  for (int r = 0; r < c.slots; ++r) {
    if (held[r]) continue;
    s.spare_slot.push_back(r);
    s.spare_genes.insert(s.spare_genes.end(), row(r), row(r) + c.length);
  }
  return s;
}

namespace {

Status check_slot(const EsConstants& c, const char* field, std::size_t i, std::int32_t slot) {
  if (slot >= 0 && slot < c.slots) return Status::ok();
  return snapshot_error(std::string(field) + "[" + std::to_string(i) + "] = " + std::to_string(slot) +
                        " is not a row of this job: must be in [0, slots = " + std::to_string(c.slots) + ")");
}

template <class T>
Status check_slots(const EsConstants& c, const char* field, const std::vector<T>& slots) {
  for (std::size_t i = 0; i < slots.size(); ++i) EVO_RETURN_IF_ERROR(check_slot(c, field, i, slots[i]));
  return Status::ok();
}

}  // namespace

Status check_snapshot(const EsConstants& c, const Snapshot& s) {
  const auto mu = static_cast<std::uint64_t>(c.mu);
  const auto lambda = static_cast<std::uint64_t>(c.lambda);
  const auto length = static_cast<std::uint64_t>(c.length);
  const auto L = static_cast<std::size_t>(c.length);

  // sizes
  EVO_RETURN_IF_ERROR(check_strategy_state(Strategy::kGa, c.length, s));
  EVO_RETURN_IF_ERROR(check_size("parent_slot", s.parent_slot.size(), mu, "mu"));
  EVO_RETURN_IF_ERROR(check_size("parent_fitness", s.parent_fitness.size(), mu, "mu"));
  EVO_RETURN_IF_ERROR(check_size("parent_genes", s.parent_genes.size(), mu * length, "mu x L"));
  EVO_RETURN_IF_ERROR(check_size("plan_a", s.plan_a.size(), lambda, "lambda"));
  EVO_RETURN_IF_ERROR(check_size("plan_b", s.plan_b.size(), lambda, "lambda"));
  EVO_RETURN_IF_ERROR(check_size("plan_cut", s.plan_cut.size(), lambda, "lambda"));
  EVO_RETURN_IF_ERROR(check_size("offspring_slot", s.offspring_slot.size(), lambda, "lambda"));
  EVO_RETURN_IF_ERROR(check_size("offspring_fitness", s.offspring_fitness.size(), lambda, "lambda"));
  EVO_RETURN_IF_ERROR(check_size("offspring_genes", s.offspring_genes.size(), lambda * length, "lambda x L"));
  if (s.champion.slot >= 0) {
    EVO_RETURN_IF_ERROR(check_size("champion_genes", s.champion_genes.size(), length, "L"));
  } else if (!s.champion_genes.empty()) {
    return snapshot_error("champion_genes has " + std::to_string(s.champion_genes.size()) +
                          " values, but champion.slot = -1 (no champion yet) needs none");
  }
  EVO_RETURN_IF_ERROR(
      check_size("spare_genes", s.spare_genes.size(), s.spare_slot.size() * length, "spare_slot entries x L"));

  // generation and the values that index
  EVO_RETURN_IF_ERROR(check_generation(s));
  if (s.champion.slot < -1 || s.champion.slot >= c.slots) {
    return snapshot_error("champion.slot = " + std::to_string(s.champion.slot) +
                          " is not in [-1, slots = " + std::to_string(c.slots) + ")");
  }
  // the step writes the parents best first, and the CUDA step ranks the pool by that order
  for (std::size_t i = 1; i < s.parent_fitness.size(); ++i) {
    if (descending_key(s.parent_fitness[i]) < descending_key(s.parent_fitness[i - 1])) {
      return snapshot_error("parent_fitness[" + std::to_string(i) + "] = " + std::to_string(s.parent_fitness[i]) +
                            " is better than parent_fitness[" + std::to_string(i - 1) +
                            "] = " + std::to_string(s.parent_fitness[i - 1]) + ": parents are stored best first");
    }
  }
  EVO_RETURN_IF_ERROR(check_slots(c, "parent_slot", s.parent_slot));
  EVO_RETURN_IF_ERROR(check_slots(c, "plan_a", s.plan_a));
  EVO_RETURN_IF_ERROR(check_slots(c, "plan_b", s.plan_b));
  EVO_RETURN_IF_ERROR(check_slots(c, "offspring_slot", s.offspring_slot));
  EVO_RETURN_IF_ERROR(check_slots(c, "spare_slot", s.spare_slot));
  for (std::size_t j = 0; j < s.plan_cut.size(); ++j) {
    if (s.plan_cut[j] < 1 || s.plan_cut[j] > c.length) {
      return snapshot_error("plan_cut[" + std::to_string(j) + "] = " + std::to_string(s.plan_cut[j]) +
                            " is not in [1, L = " + std::to_string(c.length) + "]");
    }
  }

  // rows: parents (and the champion) may share one if their genes agree; offspring and
  // spare rows are nobody else's; every row is somebody's
  enum Holder : char { kNobody, kParent, kChampion, kOffspring, kSpare };
  std::vector<char> holder(static_cast<std::size_t>(c.slots), kNobody);
  std::vector<const float*> genes_of(static_cast<std::size_t>(c.slots), nullptr);
  const auto hold_shared = [&](const std::string& who, std::int32_t row, const float* genes, Holder h) -> Status {
    if (genes_of[row] && !std::equal(genes, genes + L, genes_of[row],
                                     [](float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; })) {
      return snapshot_error(who + " shares row " + std::to_string(row) + " with a parent, but their genes differ");
    }
    if (!genes_of[row]) genes_of[row] = genes;
    if (holder[row] == kNobody) holder[row] = h;
    return Status::ok();
  };
  for (std::size_t i = 0; i < s.parent_slot.size(); ++i) {
    EVO_RETURN_IF_ERROR(
        hold_shared("parent " + std::to_string(i), s.parent_slot[i], s.parent_genes.data() + i * L, kParent));
  }
  if (s.champion.slot >= 0) {
    EVO_RETURN_IF_ERROR(hold_shared("the champion", s.champion.slot, s.champion_genes.data(), kChampion));
  }
  for (std::size_t j = 0; j < s.plan_a.size(); ++j) {
    for (const auto& [field, row] : {std::pair{"plan_a", s.plan_a[j]}, std::pair{"plan_b", s.plan_b[j]}}) {
      if (holder[row] != kParent) {
        return snapshot_error(std::string(field) + "[" + std::to_string(j) + "] = " + std::to_string(row) +
                              " is not a parent's row");
      }
    }
  }
  const auto hold_alone = [&](const char* field, std::size_t i, std::int32_t row, Holder h) -> Status {
    if (holder[row] != kNobody) {
      return snapshot_error(std::string(field) + "[" + std::to_string(i) + "] = " + std::to_string(row) +
                            " is a row already held by a parent, the champion or another offspring or spare row");
    }
    holder[row] = h;
    return Status::ok();
  };
  for (std::size_t j = 0; j < s.offspring_slot.size(); ++j) {
    EVO_RETURN_IF_ERROR(hold_alone("offspring_slot", j, s.offspring_slot[j], kOffspring));
  }
  for (std::size_t i = 0; i < s.spare_slot.size(); ++i) {
    EVO_RETURN_IF_ERROR(hold_alone("spare_slot", i, s.spare_slot[i], kSpare));
  }
  for (int r = 0; r < c.slots; ++r) {
    if (holder[r] == kNobody) {
      return snapshot_error("row " + std::to_string(r) +
                            " is held by no parent, offspring or the champion and is missing from spare_slot");
    }
  }
  return Status::ok();
}

void apply_snapshot(const EsConstants& c, const Snapshot& s, PopulationView& host) {
  const auto L = static_cast<std::size_t>(c.length);
  const auto put_row = [&](std::int32_t slot, const float* genes) {
    float* row = host.genes + static_cast<std::size_t>(slot) * c.row_stride;
    std::copy(genes, genes + L, row);
    std::fill(row + L, row + c.row_stride, 0.0f);
  };
  std::copy(s.parent_slot.begin(), s.parent_slot.end(), host.parent_slot);
  std::copy(s.parent_fitness.begin(), s.parent_fitness.end(), host.parent_fitness);
  std::copy(s.plan_a.begin(), s.plan_a.end(), host.plan_a);
  std::copy(s.plan_b.begin(), s.plan_b.end(), host.plan_b);
  std::copy(s.plan_cut.begin(), s.plan_cut.end(), host.plan_cut);
  std::copy(s.offspring_slot.begin(), s.offspring_slot.end(), host.offspring_slot);
  std::copy(s.offspring_fitness.begin(), s.offspring_fitness.end(), host.offspring_fitness);
  for (std::size_t i = 0; i < s.parent_slot.size(); ++i) put_row(s.parent_slot[i], s.parent_genes.data() + i * L);
  for (std::size_t j = 0; j < s.offspring_slot.size(); ++j) {
    put_row(s.offspring_slot[j], s.offspring_genes.data() + j * L);
  }
  if (s.champion.slot >= 0) put_row(s.champion.slot, s.champion_genes.data());
  for (std::size_t i = 0; i < s.spare_slot.size(); ++i) put_row(s.spare_slot[i], s.spare_genes.data() + i * L);
  *host.champion = s.champion;
  *host.stats = s.stats;
}

namespace {

// The reference backend: every operator's _ref function on host memory, on the job's threads.
class CpuEngine final : public Engine {
 public:
  CpuEngine(const JobModel& m, const EsConstants& c, TaskEvaluator* evaluator)
      : m_(m), c_(c), state_(c), threads_(m.threads), evaluator_(evaluator) {}

  const char* backend() const override { return "cpu"; }
  std::string device() const override { return "host, " + std::to_string(threads_.threads()) + " threads"; }
  LaunchShape launch_shape() const override { return {}; }

  Expected<GenerationStats> start() override {
    init_population_ref(c_, state_.view, threads_);
    EVO_RETURN_IF_ERROR(evaluate_rows(c_.mu, 0));
    replace_ref(c_, state_.view, replace_args(c_, 0));
    generation_ = 0;
    breed_ref(c_, state_.view, 1, threads_);
    return state_.stats;
  }

  Status evaluate() override { return evaluate_rows(c_.lambda, generation_ + 1); }

  Expected<GenerationStats> tell() override {
    ++generation_;
    replace_ref(c_, state_.view, replace_args(c_, static_cast<std::uint32_t>(generation_)));
    breed_ref(c_, state_.view, static_cast<std::uint32_t>(generation_ + 1), threads_);
    return state_.stats;
  }

  Expected<Snapshot> snapshot() override { return make_snapshot(c_, generation_, state_.view); }

  Expected<ChampionCopy> champion() override {
    ChampionCopy out{*state_.view.champion, {}};
    if (out.champion.slot >= 0) {
      const float* row = state_.view.genes + static_cast<std::size_t>(out.champion.slot) * c_.row_stride;
      out.genes.assign(row, row + c_.length);
    }
    return out;
  }

  Status restore(const Snapshot& s) override {
    EVO_RETURN_IF_ERROR(check_snapshot(c_, s));
    apply_snapshot(c_, s, state_.view);
    generation_ = s.generation;
    return Status::ok();
  }

 private:
  Status evaluate_rows(int count, std::int64_t generation) {
    const tasks::GenomeBatch batch{state_.view.genes, c_.row_stride, c_.length, state_.view.offspring_slot, count};
    if (evaluator_) return evaluator_->evaluate(generation, batch, state_.view.offspring_fitness);
    tasks::evaluate_analytic_ref(m_.task, batch, state_.view.offspring_fitness, threads_);
    return Status::ok();
  }

  JobModel m_;
  EsConstants c_;
  HostState state_;
  ThreadPool threads_;        // its workers start with the first operator that splits its work
  TaskEvaluator* evaluator_;  // null: the analytic task
  std::int64_t generation_ = 0;
};

}  // namespace

std::uint64_t state_bytes(const JobModel& m) {
  return m.strategy == Strategy::kGa ? state_bytes(es_constants(m))
                                     : distribution_state_bytes(distribution_constants(m));
}

std::uint64_t cpu_state_limit_bytes() {
  const long pages = sysconf(_SC_PHYS_PAGES);
  const long page = sysconf(_SC_PAGESIZE);
  return pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) / 2 : 0;
}

Expected<std::unique_ptr<Engine>> make_cpu_engine(const JobModel& m, TaskEvaluator* evaluator) {
  const std::uint64_t need = state_bytes(m);
  const std::uint64_t limit = cpu_state_limit_bytes();
  if (need > limit) {
    const std::uint64_t genomes = static_cast<std::uint64_t>(m.slots) * static_cast<std::uint64_t>(m.row_stride);
    return resource_exhausted("the job needs " + std::to_string(need) + " bytes of host memory for its population (" +
                              std::to_string(genomes * sizeof(float)) +
                              " of them genomes); the CPU backend allows half of the machine's memory, " +
                              std::to_string(limit) + " bytes");
  }
  if (m.strategy != Strategy::kGa) return make_cpu_distribution_engine(m, evaluator);
  return std::unique_ptr<Engine>(new CpuEngine(m, es_constants(m), evaluator));
}

Expected<Backend> resolve_backend(const JobModel& m, bool have_device) {
  if (m.backend == Backend::kCuda && !have_device) {
    return failed_precondition(
        "backend = \"cuda\", but this machine has no usable CUDA device (backends of this build: " +
        compiled_backends() + "): use backend \"cpu\" or \"auto\"");
  }
  if (m.backend == Backend::kAuto) return have_device ? Backend::kCuda : Backend::kCpu;
  return m.backend;
}

Expected<std::unique_ptr<Engine>> make_engine(const JobModel& m, const LaunchShape& shape, TaskEvaluator* evaluator) {
  auto backend = resolve_backend(m, cuda_device_available());
  if (!backend) return backend.status();
  if (is_robot_task(m.kind) && evaluator == nullptr) {
    return failed_precondition("the " + m.spec.task() + " task needs a physics evaluator (server/sim)");
  }
  TaskEvaluator* robots = is_robot_task(m.kind) ? evaluator : nullptr;
  if (*backend == Backend::kCuda) return make_cuda_engine(m, shape, robots);
  if (robots != nullptr && robots->reads_device_genomes()) {
    return failed_precondition(
        "the CPU backend holds the genomes on the host, but the evaluator reads them on the device");
  }
  return make_cpu_engine(m, robots);
}

}  // namespace evo::es
