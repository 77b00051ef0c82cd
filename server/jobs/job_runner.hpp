// The generation loop of one job: builds its engine (and physics for the walk task), starts or
// restores it, and runs generations until a budget limit or a stop request, reporting each
// generation and each checkpoint to its hooks (the job manager). Knows nothing of gRPC.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "es/engine.hpp"
#include "evo/job_spec.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"

namespace evo::jobs {

// Why a run should stop before its next generation.
enum class StopRequest { kNone, kPause, kCancel, kShutdown };

// What a run needs.
struct RunSetup {
  std::string id;                      // job id, for champion provenance and logs
  JobModel model;                      // the compiled spec
  int threads = 0;                     // CPU threads of the job (0: one per core)
  int checkpoint_every = 10;           // generations between checkpoints and kept champions...
  double checkpoint_seconds = 0.0;     // ...and at least this much running time between checkpoints, s
  std::optional<es::Snapshot> resume;  // restore this state instead of starting afresh
  double running_seconds = 0.0;        // running time before this run, s
};

// How a run reports to, and is steered by, its owner. Called from the run's thread.
class RunHooks {
 public:
  virtual ~RunHooks() = default;
  // The engine is ready on `backend` ("cpu" or "cuda"), on `device`, holding `state_bytes`;
  // `controllers`: where a robot task's controllers run ("cpu" or "gpu"), empty otherwise.
  virtual void started(const std::string& backend, const std::string& device, std::uint64_t state_bytes,
                       const std::string& controllers) = 0;
  // A generation has finished.
  virtual Status generation_done(const v1::GenerationReport& report) = 0;
  // The champion as of generation `as_of`, at generation 0, every checkpoint_every generations and
  // before every checkpoint: its file when it changed since the last call or `final` (else empty).
  // `final`: the job ends here.
  virtual Status champion(std::int64_t as_of, const std::string& champion_file, bool final) = 0;
  // The state after `snapshot.generation`, after the champion of that moment. `final`: the job ends
  // here (its budget is reached, or it is cancelled); a budget's final state is what ExtendJob continues.
  virtual Status checkpoint(const es::Snapshot& snapshot, bool final) = 0;
  // Polled before each generation.
  virtual StopRequest stop_requested() = 0;
};

// How a run ended (errors come back as a Status instead).
struct RunResult {
  StopRequest stopped_by = StopRequest::kNone;  // kNone: a budget limit was reached
  std::string budget;                           // which: "generations", "target_fitness" or "max_seconds"
};

// The budget limit ("generations", "target_fitness" or "max_seconds") that a job at `generation`, with
// `best_ever` and `running_seconds`, has reached, or nullptr.
const char* budget_reached(const JobModel& m, std::int64_t generation, float best_ever, double running_seconds);

// Runs the job's generations on the calling thread.
Expected<RunResult> run_job(const RunSetup& setup, RunHooks& hooks);

}  // namespace evo::jobs
