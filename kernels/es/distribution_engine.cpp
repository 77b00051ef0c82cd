// The distribution strategies' snapshots and their CPU engine.
#include "es/distribution_engine.hpp"

#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "es/openai_es.hpp"
#include "es/pgpe.hpp"
#include "es/snapshot_check.hpp"
#include "evo/parallel.hpp"
#include "tasks/analytic.hpp"

namespace evo::es {

std::uint64_t distribution_state_bytes(const DistributionConstants& c) {
  gpu::Carver counter(nullptr);
  DistributionView v{};
  lay_out_distribution(c, counter, v);
  return counter.used();
}

Status check_distribution_snapshot(const DistributionConstants& c, const Snapshot& s) {
  EVO_RETURN_IF_ERROR(check_strategy_state(c.strategy, c.length, s));
  const std::pair<const char*, std::size_t> population_arrays[] = {{"parent_slot", s.parent_slot.size()},
                                                                   {"parent_fitness", s.parent_fitness.size()},
                                                                   {"parent_genes", s.parent_genes.size()},
                                                                   {"plan_a", s.plan_a.size()},
                                                                   {"plan_b", s.plan_b.size()},
                                                                   {"plan_cut", s.plan_cut.size()},
                                                                   {"offspring_slot", s.offspring_slot.size()},
                                                                   {"offspring_fitness", s.offspring_fitness.size()},
                                                                   {"offspring_genes", s.offspring_genes.size()},
                                                                   {"spare_slot", s.spare_slot.size()},
                                                                   {"spare_genes", s.spare_genes.size()}};
  for (const auto& [field, size] : population_arrays) EVO_RETURN_IF_ERROR(check_absent(field, size, c.strategy));
  EVO_RETURN_IF_ERROR(check_generation(s));
  if (s.champion.slot != -1 && s.champion.slot != champion_row(c)) {
    return snapshot_error(
        "champion.slot = " + std::to_string(s.champion.slot) +
        " is not -1 (no champion yet) or the champion's row M + 1 = " + std::to_string(champion_row(c)));
  }
  return check_size("champion_genes", s.champion_genes.size(),
                    s.champion.slot < 0 ? 0 : static_cast<std::uint64_t>(c.length),
                    s.champion.slot < 0 ? "0 with no champion" : "L");
}

namespace {

// The reference backend: the _ref functions on one host allocation laid out as the CUDA engine's arena.
class CpuDistributionEngine final : public Engine {
 public:
  CpuDistributionEngine(const JobModel& m, TaskEvaluator* evaluator)
      : m_(m),
        c_(distribution_constants(m)),
        arena_(distribution_state_bytes(c_), 0),
        threads_(m.threads),
        evaluator_(evaluator) {
    gpu::Carver carver(arena_.data());
    lay_out_distribution(c_, carver, view_);
    for (int r = 0; r <= c_.samples; ++r) view_.rows[r] = r;
  }

  const char* backend() const override { return "cpu"; }
  std::string device() const override { return "host, " + std::to_string(threads_.threads()) + " threads"; }
  LaunchShape launch_shape() const override { return {}; }

  Expected<GenerationStats> start() override {
    init_distribution_ref(c_, es_constants(m_), view_, threads_);
    generation_ = 0;
    sample_ref(c_, view_, 0, threads_);
    EVO_RETURN_IF_ERROR(evaluate_rows(0));
    update();
    return *view_.stats;
  }

  Status evaluate() override { return evaluate_rows(generation_ + 1); }

  Expected<GenerationStats> tell() override {
    ++generation_;
    update();
    return *view_.stats;
  }

  Expected<Snapshot> snapshot() override {
    Snapshot s;
    s.strategy = c_.strategy;
    s.generation = generation_;
    EVO_RETURN_IF_ERROR(for_each_state_array(s, view_, [&](std::vector<float>& to, const float* from) {
      to.assign(from, from + c_.length);
      return Status::ok();
    }));
    s.champion = *view_.champion;
    const float* champion = row_of(c_, view_, champion_row(c_));
    if (s.champion.slot >= 0) s.champion_genes.assign(champion, champion + c_.length);
    s.stats = *view_.stats;
    return s;
  }

  Expected<ChampionCopy> champion() override {
    ChampionCopy out{*view_.champion, {}};
    const float* row = row_of(c_, view_, champion_row(c_));
    if (out.champion.slot >= 0) out.genes.assign(row, row + c_.length);
    return out;
  }

  Status restore(const Snapshot& s) override {
    EVO_RETURN_IF_ERROR(check_distribution_snapshot(c_, s));
    EVO_RETURN_IF_ERROR(for_each_state_array(s, view_, [](const std::vector<float>& from, float* to) {
      std::copy(from.begin(), from.end(), to);
      return Status::ok();
    }));
    *view_.champion = s.champion;
    std::copy(s.champion_genes.begin(), s.champion_genes.end(), row_of(c_, view_, champion_row(c_)));
    *view_.stats = s.stats;
    generation_ = s.generation;
    sample_ref(c_, view_, static_cast<std::uint32_t>(generation_ + 1), threads_);
    return Status::ok();
  }

 private:
  // rows 0 .. M of generation g on the task
  Status evaluate_rows(std::int64_t g) {
    const tasks::GenomeBatch batch{view_.genes, c_.row_stride, c_.length, view_.rows, c_.samples + 1};
    if (evaluator_) return evaluator_->evaluate(g, batch, view_.fitness);
    tasks::evaluate_analytic_ref(m_.task, batch, view_.fitness, threads_);
    return Status::ok();
  }

  // the end of generation generation_: ranking, champion and statistics, the distribution's update, then the
  // next generation's samples
  void update() {
    const auto g = static_cast<std::uint32_t>(generation_);
    rank_ref(c_, view_, g);
    if (c_.strategy == Strategy::kOpenAiEs) {
      openai_update_ref(c_, view_, g, threads_);
    } else {
      pgpe_update_ref(c_, view_, g, threads_);
    }
    sample_ref(c_, view_, g + 1, threads_);
  }

  JobModel m_;
  DistributionConstants c_;
  std::vector<char> arena_;
  DistributionView view_{};
  ThreadPool threads_;        // its workers start with the first operator that splits its work
  TaskEvaluator* evaluator_;  // null: the analytic task
  std::int64_t generation_ = 0;
};

}  // namespace

Expected<std::unique_ptr<Engine>> make_cpu_distribution_engine(const JobModel& m, TaskEvaluator* evaluator) {
  return std::unique_ptr<Engine>(new CpuDistributionEngine(m, evaluator));
}

}  // namespace evo::es
