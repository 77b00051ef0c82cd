// The job manager's private parts that its source files share: a job's entry, the record fields
// that follow its progress, and the names they use.
#pragma once

#include <google/protobuf/util/time_util.h>

#include <cstdint>
#include <functional>
#include <limits>
#include <mutex>
#include <vector>

#include "evo/job_spec.hpp"
#include "evo/v1/evo.pb.h"
#include "evo/v1/job_state.hpp"
#include "jobs/job_runner.hpp"

namespace evo::jobs {

using google::protobuf::util::TimeUtil;
using v1::is_final;
using v1::state_name;

// A job's record, history and run; every field is guarded by JobManager::mu_. What watchers read
// (history, published, version, wakes) is also guarded by watch_mu: it is written holding both
// and read holding either, so that a watch never waits for mu_, which is held across disk writes.
struct JobEntry {
  v1::Job job;
  std::vector<v1::GenerationReport> history;  // history[g] is generation g
  std::mutex watch_mu;
  v1::Job published;                         // the record as watchers see it
  JobModel model;                            // compiled from job.spec, backend resolved for this server
  std::uint64_t version = 1;                 // bumped at every change of the record that watchers see
  std::vector<std::function<void()>> wakes;  // watchers waiting for the next change
  bool deleted = false;                      // the job is gone (JobManager::remove): watchers end
  StopRequest stop = StopRequest::kNone;     // asked of the running run
  bool running = false;                      // a run thread owns the job
  std::uint64_t device_bytes = 0;            // device memory reserved by its run (CUDA backend)
  bool allocated = false;                    // its run has allocated them (free memory shows it)
};

// The record's fields that follow the generation reports.
inline void record_progress(const v1::GenerationReport& report, v1::Job& job) {
  job.set_generation(report.generation());
  job.set_evaluations(report.evaluations());
  job.set_best_fitness(report.best_ever());
  job.set_best_generation(report.best_ever_generation());
  job.set_running_seconds(report.elapsed_seconds());
}

// The robot's name in a record (Job.robot): empty for the analytic tasks.
inline std::string robot_name(const JobModel& model) { return is_robot_task(model.kind) ? model.robot->name : ""; }

// The same fields before generation 0 is done.
inline void clear_progress(v1::Job& job) {
  job.set_generation(-1);
  job.set_evaluations(0);
  job.set_best_fitness(std::numeric_limits<float>::quiet_NaN());
  job.set_best_generation(-1);
  job.set_running_seconds(0.0);
}

}  // namespace evo::jobs
