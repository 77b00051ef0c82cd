// The job manager: construction, submission, the requests that change a job's state (cancel,
// pause, resume), delete it, archive it or edit its labels, and shutdown. Its other parts are in
// job_recovery, job_admission, job_run, job_watch and job_queries.cpp.
#include "jobs/job_manager.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "es/engine.hpp"
#include "evo/job_spec.hpp"
#include "evo/parallel.hpp"
#include "gpu/device_info.hpp"
#include "jobs/job_entry.hpp"
#include "sim/walk_task.hpp"

namespace evo::jobs {

namespace {

constexpr std::size_t kMaxIdBytes = 64;

Status not_found(const std::string& id) { return {StatusCode::kNotFound, "no job has id \"" + id + "\""}; }

// The compiled job with its backend resolved, or why this server can never run it (what only has to
// wait is queued).
Expected<JobModel> runnable_model(const v1::JobSpec& wire) {
  auto model = compile_job(wire);
  if (!model) return model.status();
  // refuse what can never run here; what only has to wait is queued
  const std::optional<gpu::DeviceInfo> device = gpu::cuda_device_info();
  auto backend = es::resolve_backend(*model, device.has_value());
  if (!backend) return backend.status();
  EVO_RETURN_IF_ERROR(sim::check_placement(*model, *backend, device.has_value()));
  const std::uint64_t bytes = es::state_bytes(*model);
  if (*backend == Backend::kCpu && bytes > es::cpu_state_limit_bytes()) {
    return resource_exhausted("the job needs " + std::to_string(bytes) +
                              " bytes of host memory; the CPU backend "
                              "allows " +
                              std::to_string(es::cpu_state_limit_bytes()) +
                              " (half of this machine's): use fewer individuals or genes");
  }
  if (*backend == Backend::kCuda && bytes > device->total_bytes) {
    return resource_exhausted("the job needs " + std::to_string(bytes) + " bytes of device memory; " + device->name +
                              " has " + std::to_string(device->total_bytes) + " in all (" +
                              std::to_string(device->free_bytes) + " free): use fewer individuals or genes");
  }

  model->backend = *backend;
  return model;
}

}  // namespace

JobManager::JobManager(const ManagerConfig& config, std::unique_ptr<store::JobStore> store)
    : config_(config), store_(std::move(store)) {
  config_.worker_threads = resolve_threads(config_.worker_threads);
  started_unix_ms_ = TimeUtil::TimestampToMilliseconds(TimeUtil::GetCurrentTime());
}

JobManager::~JobManager() { shutdown(); }

Expected<std::shared_ptr<JobManager::Entry>> JobManager::find(const std::string& id) const {
  if (id.empty() || id.size() > kMaxIdBytes) {
    return invalid_argument("id has " + std::to_string(id.size()) + " bytes: must be 1 to " +
                            std::to_string(kMaxIdBytes) + ", e.g. \"job-000001\"");
  }
  const auto it = jobs_.find(id);
  if (it == jobs_.end()) return not_found(id);
  return it->second;
}

Status JobManager::save(const Entry& entry) { return store_->save_job(entry.job); }

Expected<v1::Job> JobManager::submit(const v1::JobSpec& wire) {
  auto model = runnable_model(wire);
  if (!model) return model.status();
  const std::uint64_t bytes = es::state_bytes(*model);
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  if (shutting_down_) return unavailable("evod is shutting down and accepts no jobs");
  auto entry = std::make_shared<Entry>();
  v1::Job& job = entry->job;
  job.set_id(store_->next_id());
  *job.mutable_spec() = model->spec;
  job.set_state(v1::JOB_STATE_QUEUED);
  clear_progress(job);
  job.set_generations_budget(model->generations);
  job.set_genome_length(model->length);
  job.set_state_bytes(bytes);
  job.set_checkpoint_generation(-1);
  job.set_robot(robot_name(*model));
  *job.mutable_created_at() = TimeUtil::GetCurrentTime();
  entry->model = std::move(*model);
  EVO_RETURN_IF_ERROR(store_->create(job));
  spdlog::info("{}: submitted: task {}, {} genes, mu {}, lambda {}, {} generations, seed {}", job.id(),
               entry->model.spec.task(), entry->model.length, entry->model.mu, entry->model.lambda,
               entry->model.generations, entry->model.seed);
  entry->published = job;
  jobs_.emplace(job.id(), entry);
  schedule();
  return entry->job;
}

Expected<v1::Job> JobManager::cancel(const std::string& id) {
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  auto found = find(id);
  if (!found) return found.status();
  Entry& e = **found;
  if (is_final(e.job.state())) {
    return failed_precondition(id + " has already ended (" + state_name(e.job.state()) + "): nothing to cancel");
  }
  if (e.running) {
    e.stop = StopRequest::kCancel;
    e.job.set_stop_requested(v1::JOB_STOP_CANCEL);  // on disk before the answer: a crash cannot undo it
    e.job.set_message("cancel requested: stops after the current generation");
  } else {
    e.job.set_message("cancelled while " + state_name(e.job.state()));
    e.job.set_state(v1::JOB_STATE_CANCELLED);
    *e.job.mutable_finished_at() = TimeUtil::GetCurrentTime();
    EVO_RETURN_IF_ERROR(store_->sync_history(id));
    spdlog::info("{}: {}", id, e.job.message());
  }
  EVO_RETURN_IF_ERROR(save(e));
  if (is_final(e.job.state())) store_->drop_checkpoint(id).is_ok();
  changed(e);
  return e.job;
}

Expected<v1::Job> JobManager::pause(const std::string& id) {
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  auto found = find(id);
  if (!found) return found.status();
  Entry& e = **found;
  if (e.job.state() != v1::JOB_STATE_QUEUED && e.job.state() != v1::JOB_STATE_RUNNING) {
    return failed_precondition(id + " is " + state_name(e.job.state()) + ": only queued or running jobs pause");
  }
  if (e.running) {
    if (e.stop != StopRequest::kNone) return failed_precondition(id + " is already stopping: " + e.job.message());
    e.stop = StopRequest::kPause;
    e.job.set_stop_requested(v1::JOB_STOP_PAUSE);
    e.job.set_message("pause requested: stops after the current generation");
  } else {
    e.job.set_state(v1::JOB_STATE_PAUSED);
    e.job.set_message("paused while queued");
    spdlog::info("{}: paused while queued", id);
  }
  EVO_RETURN_IF_ERROR(save(e));
  changed(e);
  return e.job;
}

Expected<v1::Job> JobManager::resume(const std::string& id) {
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  auto found = find(id);
  if (!found) return found.status();
  Entry& e = **found;
  if (e.job.state() != v1::JOB_STATE_PAUSED) {
    return failed_precondition(id + " is " + state_name(e.job.state()) + ": only paused jobs resume");
  }
  e.job.set_state(v1::JOB_STATE_QUEUED);
  e.job.set_message(e.job.checkpoint_generation() >= 0
                        ? "resumed: continues from generation " + std::to_string(e.job.checkpoint_generation())
                        : "resumed");
  spdlog::info("{}: resumed", id);
  EVO_RETURN_IF_ERROR(save(e));
  changed(e);
  schedule();
  return e.job;
}

Expected<v1::Job> JobManager::extend(const v1::ExtendJobRequest& request) {
  const std::string& id = request.id();
  const v1::Budget& more = request.budget();
  if (!more.has_generations() && !more.has_target_fitness() && !more.has_max_seconds()) {
    return invalid_argument(
        "budget sets no field: give budget.generations, budget.target_fitness or budget.max_seconds");
  }
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  auto found = find(id);
  if (!found) return found.status();
  Entry& e = **found;
  v1::Job& job = e.job;
  if (job.state() != v1::JOB_STATE_SUCCEEDED) {
    return failed_precondition(id + " is " + state_name(job.state()) +
                               ": only a job that its budget ended (SUCCEEDED) is extended" +
                               (is_final(job.state()) ? "" : "; change a live job's budget by cancelling it first"));
  }
  if (job.checkpoint_generation() != job.generation() || !store_->has_checkpoint(id)) {
    return failed_precondition(id +
                               " has no final state kept (it ended under an evod that did not keep them): it "
                               "cannot continue");
  }
  v1::JobSpec spec = job.spec();
  spec.mutable_budget()->MergeFrom(more);
  auto model = runnable_model(spec);
  if (!model) return model.status();
  if (const char* limit = budget_reached(*model, job.generation(), job.best_fitness(), job.running_seconds())) {
    return failed_precondition(
        fmt::format("{} is at generation {} (best fitness {}, {:.1f} s): the new budget's {} is "
                    "already reached",
                    id, job.generation(), job.best_fitness(), job.running_seconds(), limit));
  }
  // the record on disk first: a failed write leaves the job as it was
  v1::Job extended = job;
  *extended.mutable_spec() = model->spec;
  extended.set_generations_budget(model->generations);
  extended.set_state(v1::JOB_STATE_QUEUED);
  extended.clear_finished_at();
  extended.set_message("extended: continues from generation " + std::to_string(job.generation()));
  EVO_RETURN_IF_ERROR(store_->save_job(extended));
  job = std::move(extended);
  e.model = std::move(*model);
  spdlog::info("{}: {} to {} generations", id, job.message(), job.generations_budget());
  changed(e);
  const v1::Job answer = job;  // as extended: it may be running already when schedule() returns
  schedule();
  return answer;
}

Expected<v1::Job> JobManager::remove(const std::string& id) {
  v1::Job last;
  {
    const WakeWatchers wake(*this);
    std::lock_guard lock(mu_);
    auto found = find(id);
    if (!found) return found.status();
    Entry& e = **found;
    if (!is_final(e.job.state())) {
      return failed_precondition(id + " is " + state_name(e.job.state()) +
                                 ": only a finished job is deleted; cancel it first");
    }
    EVO_RETURN_IF_ERROR(store_->trash(id));
    {
      std::lock_guard published(e.watch_mu);
      e.deleted = true;
    }
    take_wakes(e);
    last = e.job;
    jobs_.erase(id);
    spdlog::info("{}: deleted", id);
  }
  // the job is gone already; its files are freed outside the lock (or by the next evod's start)
  if (Status s = store_->remove_trashed(id); !s.is_ok()) spdlog::warn("{}: {}", id, s.message());
  return last;
}

Expected<v1::Job> JobManager::archive(const std::string& id, bool archived) {
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  auto found = find(id);
  if (!found) return found.status();
  Entry& e = **found;
  if (e.job.archived() == archived) return e.job;
  if (archived && !is_final(e.job.state())) {
    return failed_precondition(id + " is " + state_name(e.job.state()) + ": only a finished job is archived");
  }
  v1::Job updated = e.job;
  updated.set_archived(archived);
  EVO_RETURN_IF_ERROR(store_->save_job(updated));
  e.job = std::move(updated);
  spdlog::info("{}: {}", id, archived ? "archived" : "taken out of the archive");
  changed(e);
  return e.job;
}

Expected<v1::Job> JobManager::update_labels(const v1::UpdateJobLabelsRequest& request) {
  for (const std::string& key : request.remove()) {
    EVO_RETURN_IF_ERROR(check_label_key(key));
    if (request.set().contains(key)) {
      return invalid_argument("labels key \"" + key + "\" is both set and removed: give it one or the other");
    }
  }
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  auto found = find(request.id());
  if (!found) return found.status();
  Entry& e = **found;
  v1::Job updated = e.job;
  auto& labels = *updated.mutable_spec()->mutable_labels();
  for (const std::string& key : request.remove()) labels.erase(key);
  for (const auto& [key, value] : request.set()) labels[key] = value;
  EVO_RETURN_IF_ERROR(check_labels(labels));
  EVO_RETURN_IF_ERROR(store_->save_job(updated));
  e.job = std::move(updated);
  *e.model.spec.mutable_labels() = e.job.spec().labels();  // a later run's champions carry them
  changed(e);
  return e.job;
}

void JobManager::shutdown() {
  std::unique_lock lock(mu_);
  if (!shutting_down_) spdlog::info("job manager: stopping {} running jobs", active_runs_);
  shutting_down_ = true;
  for (auto& [id, e] : jobs_) {
    if (e->running && e->stop == StopRequest::kNone) e->stop = StopRequest::kShutdown;
  }
  stopped_.wait(lock, [&] { return active_runs_ == 0; });
}

}  // namespace evo::jobs
