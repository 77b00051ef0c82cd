// The job manager's runs: the thread of one job and the hooks by which it reports back.
#include "jobs/job_manager.hpp"

#include <spdlog/spdlog.h>

#include "jobs/job_entry.hpp"
#include "jobs/job_runner.hpp"

namespace evo::jobs {

// the hooks of one run: the bridge from a job's thread back into the manager
class JobManager::Hooks final : public RunHooks {
 public:
  Hooks(JobManager& manager, std::shared_ptr<Entry> entry) : m_(manager), entry_(std::move(entry)) {}

  void started(const std::string& backend, const std::string& device, std::uint64_t state_bytes,
               const std::string& controllers) override {
    const WakeWatchers wake(m_);
    std::lock_guard lock(m_.mu_);
    v1::Job& job = entry_->job;
    job.set_backend(backend);
    job.set_device(device);
    job.set_state_bytes(state_bytes);
    job.set_controllers(controllers);
    if (!job.has_started_at()) *job.mutable_started_at() = TimeUtil::GetCurrentTime();
    entry_->allocated = true;
    spdlog::info("{}: running on {} ({}), {} bytes of state{}", job.id(), backend, device, state_bytes,
                 controllers.empty() ? "" : ", controllers on the " + controllers);
    m_.changed(*entry_);
    m_.save(*entry_).is_ok();  // a record that lags is rewritten at the next change
  }

  Status generation_done(const v1::GenerationReport& report) override {
    EVO_RETURN_IF_ERROR(m_.store_->append_report(entry_->job.id(), report));
    const WakeWatchers wake(m_);
    {
      std::lock_guard lock(m_.mu_);
      v1::Job& job = entry_->job;
      record_progress(report, job);
      {
        std::lock_guard published(entry_->watch_mu);
        entry_->history.push_back(report);
        record_progress(report, entry_->published);
      }
      m_.take_wakes(*entry_);
      spdlog::debug("{}: generation {}/{}: best ever {:.7g}, max {:.7g}, mean {:.7g}, std {:.4g} ({:.3f} s)", job.id(),
                    report.generation(), job.generations_budget(), report.best_ever(), report.max(), report.mean(),
                    report.std(), report.es_seconds() + report.evaluation_seconds());
    }
    return Status::ok();
  }

  Status champion(std::int64_t as_of, const std::string& champion_file, bool) override {
    if (champion_file.empty()) return Status::ok();
    return m_.store_->save_champion(entry_->job.id(), as_of, champion_file);
  }

  Status checkpoint(const es::Snapshot& snapshot, bool final) override {
    const std::string& id = entry_->job.id();
    // the final state stays (ExtendJob continues from it); the run's owner then saves the final
    // record (a crash in between finds the checkpoint and ends the job again)
    EVO_RETURN_IF_ERROR(m_.store_->save_checkpoint(id, snapshot));
    const WakeWatchers wake(m_);
    std::lock_guard lock(m_.mu_);
    entry_->job.set_checkpoint_generation(snapshot.generation);
    entry_->job.set_starts_without_progress(0);  // this run got somewhere
    if (final) return Status::ok();
    // the info log's progress: a line a checkpoint (the generations between them are at debug)
    const v1::Job& job = entry_->job;
    spdlog::info(
        "{}: checkpoint at generation {}/{}: best ever {:.7g} (bred in generation {}), {} evaluations in {:.1f} s", id,
        snapshot.generation, job.generations_budget(), job.best_fitness(), job.best_generation(), job.evaluations(),
        job.running_seconds());
    m_.changed(*entry_);
    if (Status s = m_.save(*entry_); !s.is_ok()) {
      spdlog::warn("{}: record not saved at its checkpoint (rewritten at the next change): {}", id, s.message());
    }
    return Status::ok();
  }

  StopRequest stop_requested() override {
    std::lock_guard lock(m_.mu_);
    return entry_->stop;
  }

 private:
  JobManager& m_;
  std::shared_ptr<Entry> entry_;
};

void JobManager::run(std::shared_ptr<Entry> entry) {
  RunSetup setup;
  {
    std::lock_guard lock(mu_);
    setup.id = entry->job.id();
    setup.model = entry->model;
    setup.threads = entry->model.threads > 0 ? entry->model.threads : config_.worker_threads;
    setup.checkpoint_every = config_.checkpoint_every;
    setup.checkpoint_seconds = config_.checkpoint_seconds;
    setup.running_seconds = entry->job.running_seconds();
  }
  // the checkpoint is read here, outside the lock: it can be as large as the population
  const Expected<RunResult> result = [&]() -> Expected<RunResult> {
    try {
      if (entry->job.checkpoint_generation() >= 0) {
        auto snapshot = store_->load_checkpoint(setup.id);
        if (!snapshot) return snapshot.status();
        setup.resume = std::move(*snapshot);
      }
      Hooks hooks(*this, entry);
      return run_job(setup, hooks);
    } catch (const std::bad_alloc&) {
      return resource_exhausted("out of host memory");
    } catch (const std::exception& e) {
      return internal_error(std::string("unexpected exception: ") + e.what());
    }
  }();

  {
    const WakeWatchers wake(*this);
    std::lock_guard lock(mu_);
    v1::Job& job = entry->job;
    const auto end = [&](v1::JobState state, const std::string& message) {
      job.set_state(state);
      job.set_message(message);
      if (is_final(state)) *job.mutable_finished_at() = TimeUtil::GetCurrentTime();
    };
    // a cancel that came while the run was stopping for another reason still wins
    const bool cancelled =
        result && (result->stopped_by == StopRequest::kCancel || entry->stop == StopRequest::kCancel);
    if (!result) {
      store_->sync_history(job.id()).is_ok();
      end(v1::JOB_STATE_FAILED,
          std::string(status_code_name(result.status().code())) + ": " + result.status().message());
    } else if (result->stopped_by == StopRequest::kNone) {
      end(v1::JOB_STATE_SUCCEEDED, result->budget);
    } else if (cancelled) {
      end(v1::JOB_STATE_CANCELLED, "cancelled after generation " + std::to_string(job.generation()));
    } else if (result->stopped_by == StopRequest::kPause) {
      end(v1::JOB_STATE_PAUSED, "paused after generation " + std::to_string(job.generation()));
    } else {  // shutdown: stays live on disk, the next evod continues it
      job.set_message("evod stopped after generation " + std::to_string(job.generation()));
    }
    job.clear_stop_requested();
    job.set_starts_without_progress(0);
    spdlog::info("{}: {}: {}", job.id(), state_name(job.state()), job.message());
    entry->running = false;
    entry->device_bytes = 0;
    // the final record first, then the checkpoint goes (a crash between them only ends the job again), except
    // a succeeded job's: ExtendJob continues from it
    if (save(*entry).is_ok() && is_final(job.state()) && job.state() != v1::JOB_STATE_SUCCEEDED) {
      store_->drop_checkpoint(job.id()).is_ok();
    }
    changed(*entry);
    schedule();
  }
  std::lock_guard lock(mu_);
  --active_runs_;
  stopped_.notify_all();
}

}  // namespace evo::jobs
