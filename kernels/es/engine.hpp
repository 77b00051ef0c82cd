// The ES engine: one job's population on one backend, driven evaluate / tell.
//
//   auto engine = make_engine(model);          // allocates everything the job needs
//   engine->start();                           // generation 0, and generation 1's offspring
//   while (...) { engine->evaluate(); auto stats = engine->tell(); }
//
// Both backends run the same operators (init, breed, replace) on the same layout and
// give bit-identical state after every phase; only the stats cross to the host.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "es/population.hpp"
#include "evo/job_spec.hpp"
#include "evo/status.hpp"
#include "tasks/analytic.hpp"

namespace evo::es {

// Launch shapes of the CUDA kernels; 0 means "time the candidates once and keep the
// fastest" (the paper's section 3.4.1). Results never depend on these.
struct LaunchShape {
  int breed_block = 0;     // threads per block of init and breeding
  int evaluate_warps = 0;  // warps per block of the analytic evaluation
};

// The full state of a population in logical order, copied to the host (tests, checkpoints).
// The GA's: every row of the genome matrix is in it once at least: the parents', the champion's,
// the offspring's and the spare ones (padding past L is always 0 and not stored). A distribution
// strategy's: what carries over between its generations (distribution.hpp), the GA's arrays empty;
// the samples are drawn again from the centre when it is restored.
struct Snapshot {
  Strategy strategy = Strategy::kGa;
  std::int64_t generation = 0;
  std::vector<std::int32_t> parent_slot;                               // [mu]
  std::vector<float> parent_fitness;                                   // [mu]
  std::vector<float> parent_genes;                                     // [mu x L], parent i's genome at i * L
  std::vector<std::int32_t> plan_a, plan_b, plan_cut, offspring_slot;  // [lambda] next breeding
  std::vector<float> offspring_fitness;                                // [lambda] last evaluated offspring
  std::vector<float> offspring_genes;  // [lambda x L] rows offspring_slot, as they are now
  Champion champion{};
  std::vector<float> champion_genes;  // [L], empty before a finite fitness
  GenerationStats stats{};
  // rows held by no parent, offspring slot or the champion, ascending: stale genomes that a
  // later replacement can hand to offspring, whose rows snapshots show before breeding
  std::vector<std::int32_t> spare_slot;  // [spare]
  std::vector<float> spare_genes;        // [spare x L], row spare_slot[i] at i * L
  // the distribution strategies' state (empty for the GA); champion.slot is then row M + 1
  std::vector<float> center;           // [L] the distribution's mean
  std::vector<float> stdev, velocity;  // pgpe: [L] each, the per-gene stds and ClipUp's velocity
  std::vector<float> adam_m, adam_v;   // openai-es: [L] each, Adam's moments (its step count is generation + 1)
  // the task evaluator's state, which engines neither fill nor restore: its owner does (the robot
  // tasks' running input statistics, sim::WalkEvaluator::state)
  std::vector<double> task_state;
};

// The champion and a host copy of its genes: one row, where a snapshot copies the whole state.
struct ChampionCopy {
  Champion champion{};
  std::vector<float> genes;  // [L], empty before a finite fitness
};

// Evaluates genomes for a task this library does not know (the robot tasks of server/sim).
class TaskEvaluator {
 public:
  virtual ~TaskEvaluator() = default;
  // Where evaluate() reads the genomes: false, host memory; true, the CUDA engine's device memory
  // (the batched GPU controllers; only the CUDA backend offers it).
  virtual bool reads_device_genomes() const = 0;
  // fitness[i] (host memory) for genome batch.rows[i] of `generation` (0: the initial population);
  // batch.genes and batch.rows are where reads_device_genomes() says, unchanged until it returns.
  // Must write every fitness; NaN ranks last. What an evaluation draws (a robot's perturbed
  // starts) may depend on the generation, never on anything else of the call.
  virtual Status evaluate(std::int64_t generation, const tasks::GenomeBatch& batch, float* fitness) = 0;
};

// One job's population and operators on a backend.
class Engine {
 public:
  virtual ~Engine() = default;

  // "cpu" or "cuda".
  virtual const char* backend() const = 0;
  // the device or processor the engine runs on, in words.
  virtual std::string device() const = 0;
  // the launch shapes in use (for CPU, zeros).
  virtual LaunchShape launch_shape() const = 0;

  // Draws, evaluates and ranks generation 0, then selects and breeds generation 1's offspring.
  virtual Expected<GenerationStats> start() = 0;
  // Evaluates the offspring on the job's task.
  virtual Status evaluate() = 0;
  // Replacement and statistics, then the next generation's selection and breeding. Breeding
  // is queued behind the statistics on the CUDA backend: they return while it runs.
  virtual Expected<GenerationStats> tell() = 0;

  // evaluate + tell.
  Expected<GenerationStats> step();

  // A host copy of the whole state.
  virtual Expected<Snapshot> snapshot() = 0;
  // A host copy of the champion alone (as in snapshot()).
  virtual Expected<ChampionCopy> champion() = 0;
  // Replaces the whole state with a snapshot taken after start() or tell() by an engine of
  // the same job, on either backend; evaluate / tell then continue exactly as there.
  // Refuses (invalid_argument, naming the field, its value and the limit) a snapshot of
  // other sizes or with inconsistent rows, leaving the state as it was.
  virtual Status restore(const Snapshot& s) = 0;
};

// The backend a compiled job runs on, given whether a CUDA device is usable (auto: CUDA when
// one is), or why it cannot run here at all (FAILED_PRECONDITION): backend cuda without a device.
Expected<Backend> resolve_backend(const JobModel& m, bool have_device);

// The engine for a compiled job on the backend it asks for (auto: CUDA when usable). Robot
// tasks need `evaluator`, which must outlive the engine; the CUDA engine copies the genomes to
// the host for one that does not read them on the device. Refuses, naming the bytes needed and
// free, a job whose state does not fit.
Expected<std::unique_ptr<Engine>> make_engine(const JobModel& m, const LaunchShape& shape = {},
                                              TaskEvaluator* evaluator = nullptr);

// The backends this build has, e.g. "cpu" or "cpu, cuda".
std::string compiled_backends();

// Whether a CUDA device is usable now (false in a CPU-only build).
bool cuda_device_available();

// Bytes of state a GA job holds on its backend, genomes included (CUDA adds sort scratch).
std::uint64_t state_bytes(const EsConstants& c);

// Bytes of state a job of any strategy holds on its backend.
std::uint64_t state_bytes(const JobModel& m);

// The most state bytes the CPU backend takes for one job: half of the machine's memory.
std::uint64_t cpu_state_limit_bytes();

// Builds the snapshot from host copies of the state arrays.
Snapshot make_snapshot(const EsConstants& c, std::int64_t generation, const PopulationView& host);

// Whether `s` can be the state of a GA job with constants `c`: its strategy, array sizes, slot numbers in
// [0, slots), every row held once by offspring or spare and consistently by parents.
Status check_snapshot(const EsConstants& c, const Snapshot& s);

// Writes a checked snapshot into host arrays laid out as a PopulationView (the inverse of
// make_snapshot): parents, plans, offspring slots and fitness, champion, stats, and every
// genome row with its padding zeroed.
void apply_snapshot(const EsConstants& c, const Snapshot& s, PopulationView& host);

// Engines of each backend for a job of any strategy (make_engine picks one).
Expected<std::unique_ptr<Engine>> make_cpu_engine(const JobModel& m, TaskEvaluator* evaluator);
Expected<std::unique_ptr<Engine>> make_cuda_engine(const JobModel& m, const LaunchShape& shape,
                                                   TaskEvaluator* evaluator);

}  // namespace evo::es
