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
  int checkpoint_every = 10;           // generations between checkpoints...
  double checkpoint_seconds = 0.0;     // ...and at least this much running time, s (fast jobs checkpoint less)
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
  // The state after `snapshot.generation`, with the champion file of that moment when the
  // champion changed since the last call or `final` (else empty). `final`: the job ends here.
  virtual Status checkpoint(const es::Snapshot& snapshot, const std::string& champion_file, bool final) = 0;
  // Polled before each generation.
  virtual StopRequest stop_requested() = 0;
};

// How a run ended (errors come back as a Status instead).
struct RunResult {
  StopRequest stopped_by = StopRequest::kNone;  // kNone: a budget limit was reached
  std::string budget;                           // which: "generations", "target_fitness" or "max_seconds"
};

// Runs the job's generations on the calling thread.
Expected<RunResult> run_job(const RunSetup& setup, RunHooks& hooks);

}  // namespace evo::jobs
