// The job manager's recovery: opening a state directory and taking back every job it holds.
#include "jobs/job_manager.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "es/engine.hpp"
#include "evo/job_spec.hpp"
#include "gpu/device_info.hpp"
#include "jobs/job_entry.hpp"
#include "sim/walk_task.hpp"

namespace evo::jobs {
namespace {

// Runs in a row that may die with evod before reaching a checkpoint; recovery fails a job that reaches it.
constexpr int kMaxStartsWithoutProgress = 2;

}  // namespace

Expected<std::unique_ptr<JobManager>> JobManager::open(const ManagerConfig& config) {
  if (config.max_running_jobs < 1 || config.max_running_jobs > 1024) {
    return invalid_argument("max_running_jobs = " + std::to_string(config.max_running_jobs) +
                            " is out of range: must be in [1, 1024]");
  }
  if (config.checkpoint_every < 1) {
    return invalid_argument("checkpoint_every = " + std::to_string(config.checkpoint_every) +
                            " is out of range: must be at least 1 generation");
  }
  auto store = store::JobStore::open(config.state_dir);
  if (!store) return store.status();
  auto recovered = (*store)->recover();
  if (!recovered) return recovered.status();
  std::unique_ptr<JobManager> m(new JobManager(config, std::move(*store)));

  const bool have_device = gpu::cuda_device_info().has_value();
  std::lock_guard lock(m->mu_);
  for (store::StoredJob& stored : *recovered) {
    auto entry = std::make_shared<Entry>();
    entry->job = std::move(stored.job);
    entry->history = std::move(stored.history);
    v1::Job& job = entry->job;
    if (!is_final(job.state())) {
      auto model = compile_job(job.spec());
      if (model) {
        auto backend = es::resolve_backend(*model, have_device);
        Status placed = backend ? sim::check_placement(*model, *backend, have_device) : backend.status();
        if (placed.is_ok())
          model->backend = *backend;
        else
          model = placed;
      }
      if (!model) {
        job.set_state(v1::JOB_STATE_FAILED);
        job.set_message("evod cannot run it any more: " + model.status().message());
        *job.mutable_finished_at() = TimeUtil::GetCurrentTime();
      } else {
        entry->model = std::move(*model);
        job.set_robot(robot_name(entry->model));
        const std::int64_t resume_at = stored.checkpoint_generation;
        // the record goes back to the checkpoint; the generations after it are recomputed
        const v1::GenerationReport* last = entry->history.empty() ? nullptr : &entry->history.back();
        if (last) {
          record_progress(*last, job);
        } else {
          clear_progress(job);
        }
        job.set_checkpoint_generation(resume_at);
        const std::string from = resume_at >= 0
                                     ? "continues from its checkpoint at generation " + std::to_string(resume_at)
                                     : "starts again from generation 0";
        // a cancel or pause that was answered before evod stopped holds, though the run never got to it
        if (job.stop_requested() == v1::JOB_STOP_CANCEL) {
          job.set_state(v1::JOB_STATE_CANCELLED);
          job.set_message(resume_at >= 0 ? "cancelled at its checkpoint at generation " + std::to_string(resume_at) +
                                               " (evod stopped before the generation after it ended)"
                                         : "cancelled before its first checkpoint (evod stopped first)");
          *job.mutable_finished_at() = TimeUtil::GetCurrentTime();
        } else if (job.stop_requested() != v1::JOB_STOP_PAUSE && job.state() == v1::JOB_STATE_RUNNING &&
                   job.starts_without_progress() >= kMaxStartsWithoutProgress) {
          job.set_state(v1::JOB_STATE_FAILED);
          job.set_message(fmt::format(
              "quarantined: evod died during each of its last {} runs before the run reached a checkpoint, so it is "
              "not started again (submit its spec again to retry)",
              job.starts_without_progress()));
          *job.mutable_finished_at() = TimeUtil::GetCurrentTime();
        } else {
          if (job.stop_requested() == v1::JOB_STOP_PAUSE) job.set_state(v1::JOB_STATE_PAUSED);
          if (job.state() == v1::JOB_STATE_RUNNING) job.set_state(v1::JOB_STATE_QUEUED);
          job.set_message(job.state() == v1::JOB_STATE_PAUSED ? "recovered, paused: " + from : "recovered: " + from);
        }
        job.clear_stop_requested();
      }
      spdlog::info("{}: recovered, {}: {}", job.id(), state_name(job.state()), job.message());
      if (m->save(*entry).is_ok() && is_final(job.state())) m->store_->drop_checkpoint(job.id()).is_ok();
    }
    entry->published = job;
    m->jobs_.emplace(job.id(), std::move(entry));
  }
  m->schedule();
  return m;
}

}  // namespace evo::jobs
