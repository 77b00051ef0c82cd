#include "jobs/job_manager.hpp"

#include <google/protobuf/util/time_util.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <system_error>
#include <thread>

#include "es/engine.hpp"
#include "evo/champion.hpp"
#include "evo/job_spec.hpp"
#include "evo/parallel.hpp"
#include "evo/sha256.hpp"
#include "evo/v1/job_state.hpp"
#include "gpu/device_info.hpp"
#include "jobs/spec_convert.hpp"

namespace evo::jobs {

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
  StopRequest stop = StopRequest::kNone;     // asked of the running run
  bool running = false;                      // a run thread owns the job
  std::uint64_t device_bytes = 0;            // device memory reserved by its run (CUDA backend)
  bool allocated = false;                    // its run has allocated them (free memory shows it)
};

namespace {

using google::protobuf::util::TimeUtil;

constexpr int kDefaultPageSize = 100;
constexpr int kMaxPageSize = 1000;
constexpr int kMaxHistoryReports = 100000;
constexpr int kDefaultHistoryReports = 10000;  // about 1 MB, under gRPC's default 4 MiB message limit
constexpr std::size_t kMaxIdBytes = 64;

using v1::is_final;
using v1::state_name;

Status not_found(const std::string& id) { return {StatusCode::kNotFound, "no job has id \"" + id + "\""}; }


// The record's fields that follow the generation reports.
void record_progress(const v1::GenerationReport& report, v1::Job& job) {
  job.set_generation(report.generation());
  job.set_evaluations(report.evaluations());
  job.set_best_fitness(report.best_ever());
  job.set_best_generation(report.best_ever_generation());
  job.set_running_seconds(report.elapsed_seconds());
}

// The same fields before generation 0 is done.
void clear_progress(v1::Job& job) {
  job.set_generation(-1);
  job.set_evaluations(0);
  job.set_best_fitness(std::numeric_limits<float>::quiet_NaN());
  job.set_best_generation(-1);
  job.set_running_seconds(0.0);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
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
      spdlog::info("{}: generation {}/{}: best ever {:.7g}, max {:.7g}, mean {:.7g}, std {:.4g} ({:.3f} s)", job.id(),
                   report.generation(), job.generations_budget(), report.best_ever(), report.max(), report.mean(),
                   report.std(), report.es_seconds() + report.evaluation_seconds());
    }
    return Status::ok();
  }

  Status checkpoint(const es::Snapshot& snapshot, const std::string& champion_file, bool final) override {
    const std::string& id = entry_->job.id();
    if (!champion_file.empty()) EVO_RETURN_IF_ERROR(m_.store_->save_champion(id, snapshot.generation, champion_file));
    // at the end only the history must be durable: the run's owner saves the final record, then
    // drops the checkpoint (a crash in between finds the checkpoint and ends the job again)
    if (final) return m_.store_->sync_history(id);
    EVO_RETURN_IF_ERROR(m_.store_->save_checkpoint(id, snapshot));
    const WakeWatchers wake(m_);
    std::lock_guard lock(m_.mu_);
    entry_->job.set_checkpoint_generation(snapshot.generation);
    spdlog::debug("{}: checkpoint at generation {}", id, snapshot.generation);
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

// ---------------------------------------------------------------------------------------------
// watching

std::optional<v1::WatchJobEvent> JobWatch::next(std::function<void()> wake) {
  JobEntry& e = *entry_;
  std::lock_guard lock(e.watch_mu);
  v1::WatchJobEvent event;
  if (!sent_record_) {
    sent_record_ = true;
    version_seen_ = e.version;
    *event.mutable_job() = e.published;
    return event;
  }
  if (next_generation_ < static_cast<std::int64_t>(e.history.size())) {
    *event.mutable_report() = e.history[static_cast<std::size_t>(next_generation_++)];
    return event;
  }
  // a change of the record, or the end (also for a watch that began after it)
  if (!finished_ && (version_seen_ != e.version || is_final(e.published.state()))) {
    version_seen_ = e.version;
    *event.mutable_job() = e.published;
    finished_ = is_final(e.published.state());
    return event;
  }
  if (!finished_) e.wakes.push_back(std::move(wake));
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// the manager

JobManager::JobManager(const ManagerConfig& config, std::unique_ptr<store::JobStore> store)
    : config_(config), store_(std::move(store)) {
  config_.worker_threads = resolve_threads(config_.worker_threads);
  started_unix_ms_ = TimeUtil::TimestampToMilliseconds(TimeUtil::GetCurrentTime());
}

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
      auto spec = job_spec_from_proto(job.spec());
      auto model = spec ? compile_job(*spec) : Expected<JobModel>(spec.status());
      if (model) {
        auto backend = es::resolve_backend(*model, have_device);
        if (backend)
          model->backend = *backend;
        else
          model = backend.status();
      }
      if (!model) {
        job.set_state(v1::JOB_STATE_FAILED);
        job.set_message("evod cannot run it any more: " + model.status().message());
        *job.mutable_finished_at() = TimeUtil::GetCurrentTime();
      } else {
        entry->model = std::move(*model);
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
        if (job.state() == v1::JOB_STATE_RUNNING) job.set_state(v1::JOB_STATE_QUEUED);
        job.set_message(job.state() == v1::JOB_STATE_PAUSED ? "recovered, paused: " + from : "recovered: " + from);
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

void JobManager::take_wakes(Entry& entry) {
  std::lock_guard lock(entry.watch_mu);
  for (auto& w : entry.wakes) deferred_wakes_.push_back(std::move(w));
  entry.wakes.clear();
}

void JobManager::changed(Entry& entry) {
  {
    std::lock_guard lock(entry.watch_mu);
    entry.published = entry.job;
    ++entry.version;
  }
  take_wakes(entry);
}

void JobManager::wake_watchers() {
  std::vector<std::function<void()>> wakes;
  {
    std::lock_guard lock(mu_);
    wakes.swap(deferred_wakes_);
  }
  for (auto& wake : wakes) wake();
}

Expected<v1::Job> JobManager::submit(const v1::JobSpec& wire) {
  auto spec = job_spec_from_proto(wire);
  if (!spec) return spec.status();
  auto model = compile_job(*spec);
  if (!model) return model.status();

  // refuse what can never run here; what only has to wait is queued
  const std::optional<gpu::DeviceInfo> device = gpu::cuda_device_info();
  auto backend = es::resolve_backend(*model, device.has_value());
  if (!backend) return backend.status();
  const std::uint64_t bytes = es::state_bytes(es::es_constants(*model));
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
  const WakeWatchers wake(*this);
  std::lock_guard lock(mu_);
  if (shutting_down_) return unavailable("evod is shutting down and accepts no jobs");
  auto entry = std::make_shared<Entry>();
  v1::Job& job = entry->job;
  job.set_id(store_->next_id());
  *job.mutable_spec() = wire;
  job.set_state(v1::JOB_STATE_QUEUED);
  clear_progress(job);
  job.set_generations_budget(model->generations);
  job.set_genome_length(model->length);
  job.set_state_bytes(bytes);
  job.set_checkpoint_generation(-1);
  *job.mutable_created_at() = TimeUtil::GetCurrentTime();
  entry->model = std::move(*model);
  EVO_RETURN_IF_ERROR(store_->create(job));
  spdlog::info("{}: submitted: task {}, {} genes, mu {}, lambda {}, {} generations, seed {}", job.id(),
               entry->model.spec.task, entry->model.length, entry->model.mu, entry->model.lambda,
               entry->model.generations, entry->model.seed);
  entry->published = job;
  jobs_.emplace(job.id(), entry);
  schedule();
  return entry->job;
}

std::uint64_t JobManager::reserved_device_bytes() const {
  std::uint64_t reserved = 0;
  for (const auto& [id, e] : jobs_) reserved += e->running ? e->device_bytes : 0;
  return reserved;
}

bool JobManager::admit(const Entry& entry, const std::optional<gpu::DeviceInfo>& device,
                       std::string& waiting_for) const {
  if (entry.model.backend != Backend::kCuda) return true;
  const std::uint64_t need = entry.job.state_bytes();
  // runs that have started but not yet allocated still take from what is free now
  std::uint64_t starting = 0;
  for (const auto& [id, e] : jobs_) starting += e->running && !e->allocated ? e->device_bytes : 0;
  const std::uint64_t free = device ? device->free_bytes : 0;
  if (device && need + starting <= free) return true;
  waiting_for = "waiting for device memory: needs " + std::to_string(need) + " bytes, " + std::to_string(free) +
                " free, " + std::to_string(reserved_device_bytes()) + " reserved by running jobs";
  return false;
}

void JobManager::schedule() {
  if (shutting_down_) return;
  int running = 0;
  for (const auto& [id, e] : jobs_) running += e->running ? 1 : 0;
  // the device is asked once per pass, and only when a CUDA job is up for admission
  std::optional<std::optional<gpu::DeviceInfo>> device;
  for (const auto& [id, e] : jobs_) {
    if (running >= config_.max_running_jobs) break;
    if (e->job.state() != v1::JOB_STATE_QUEUED || e->running) continue;
    if (e->model.backend == Backend::kCuda && !device) device = gpu::cuda_device_info();
    std::string waiting_for;
    if (!admit(*e, device.value_or(std::nullopt), waiting_for)) {
      if (e->job.message() != waiting_for) {
        e->job.set_message(waiting_for);
        changed(*e);
      }
      break;  // strict submission order: later jobs wait behind this one
    }
    if (start(e)) ++running;
  }
}

bool JobManager::start(const std::shared_ptr<Entry>& entry) {
  entry->running = true;
  entry->stop = StopRequest::kNone;
  entry->job.set_state(v1::JOB_STATE_RUNNING);
  entry->job.set_message("");
  entry->device_bytes = entry->model.backend == Backend::kCuda ? entry->job.state_bytes() : 0;
  entry->allocated = false;
  save(*entry).is_ok();
  changed(*entry);
  ++active_runs_;
  try {
    std::thread([this, entry] { run(entry); }).detach();
    return true;
  } catch (const std::system_error& e) {
    --active_runs_;
    entry->running = false;
    entry->job.set_state(v1::JOB_STATE_QUEUED);
    entry->job.set_message(std::string("evod could not start a thread for it, retried at the next change: ") +
                           e.what());
    save(*entry).is_ok();
    changed(*entry);
    return false;
  }
}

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
    spdlog::info("{}: {}: {}", job.id(), state_name(job.state()), job.message());
    entry->running = false;
    entry->device_bytes = 0;
    // the final record first, then the checkpoint goes: a crash between them only ends the job again
    if (save(*entry).is_ok() && is_final(job.state())) store_->drop_checkpoint(job.id()).is_ok();
    changed(*entry);
    schedule();
  }
  std::lock_guard lock(mu_);
  --active_runs_;
  stopped_.notify_all();
}

Expected<v1::Job> JobManager::get(const std::string& id) const {
  std::lock_guard lock(mu_);
  auto e = find(id);
  if (!e) return e.status();
  return (*e)->job;
}

Expected<v1::ListJobsResponse> JobManager::list(const v1::ListJobsRequest& request) const {
  if (request.page_size() < 0 || request.page_size() > kMaxPageSize) {
    return invalid_argument("page_size = " + std::to_string(request.page_size()) + " is out of range: must be in [0, " +
                            std::to_string(kMaxPageSize) + "]");
  }
  const int page = request.page_size() == 0 ? kDefaultPageSize : request.page_size();
  std::lock_guard lock(mu_);
  v1::ListJobsResponse response;
  for (auto it = jobs_.upper_bound(request.page_token()); it != jobs_.end(); ++it) {
    const v1::Job& job = it->second->job;
    if (!request.states().empty() &&
        std::find(request.states().begin(), request.states().end(), job.state()) == request.states().end()) {
      continue;
    }
    const bool labelled = std::all_of(request.labels().begin(), request.labels().end(), [&](const auto& kv) {
      const auto found = job.spec().labels().find(kv.first);
      return found != job.spec().labels().end() && found->second == kv.second;
    });
    if (!labelled) continue;
    if (response.jobs_size() == page) {
      response.set_next_page_token(response.jobs(page - 1).id());
      break;
    }
    v1::Job* listed = response.add_jobs();
    *listed = job;
    listed->mutable_spec()->mutable_walk()->clear_robot_file();
  }
  return response;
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

Expected<v1::GetHistoryResponse> JobManager::history(const v1::GetHistoryRequest& request) const {
  if (request.from_generation() < 0) {
    return invalid_argument("from_generation = " + std::to_string(request.from_generation()) +
                            " is out of range: must be at least 0");
  }
  if (request.max_reports() < 0 || request.max_reports() > kMaxHistoryReports) {
    return invalid_argument("max_reports = " + std::to_string(request.max_reports()) +
                            " is out of range: must be in [0, " + std::to_string(kMaxHistoryReports) + "]");
  }
  const std::int64_t most = request.max_reports() == 0 ? kDefaultHistoryReports : request.max_reports();
  std::lock_guard lock(mu_);
  auto found = find(request.id());
  if (!found) return found.status();
  const auto& history = (*found)->history;
  const auto size = static_cast<std::int64_t>(history.size());
  const std::int64_t from = std::min(request.from_generation(), size);
  const std::int64_t to = std::min(size, from + most);
  v1::GetHistoryResponse response;
  for (std::int64_t g = from; g < to; ++g) *response.add_reports() = history[static_cast<std::size_t>(g)];
  response.set_next_generation(std::max(request.from_generation(), to));
  response.set_more_available(to < size);
  return response;
}

Expected<ChampionFile> JobManager::champion(const std::string& id, std::optional<std::int64_t> generation) const {
  if (generation && *generation < 0) {
    return invalid_argument("generation = " + std::to_string(*generation) + " is out of range: must be at least 0");
  }
  {
    std::lock_guard lock(mu_);
    auto found = find(id);
    if (!found) return found.status();
  }
  auto stored = store_->load_champion(id, generation);
  if (!stored) return stored.status();
  auto record = parse_champion(stored->second, id + " champion");
  if (!record) return record.status();
  ChampionFile file;
  file.header.set_total_bytes(stored->second.size());
  file.header.set_sha256(sha256_hex(stored->second));
  file.header.set_as_of_generation(stored->first);
  file.header.set_bred_generation(record->generation);
  file.header.set_fitness(record->fitness);
  file.bytes = std::move(stored->second);
  return file;
}

Expected<std::unique_ptr<JobWatch>> JobManager::watch(const std::string& id, std::int64_t from_generation) {
  if (from_generation < 0) {
    return invalid_argument("from_generation = " + std::to_string(from_generation) +
                            " is out of range: must be at least 0");
  }
  std::lock_guard lock(mu_);
  auto found = find(id);
  if (!found) return found.status();
  return std::unique_ptr<JobWatch>(new JobWatch(*found, from_generation));
}

v1::ServerInfo JobManager::info() const {
  v1::ServerInfo info;
  info.set_version(evo_version());
  info.set_backends(es::compiled_backends());
  const std::optional<gpu::DeviceInfo> device = gpu::cuda_device_info();
  info.set_default_backend(device ? "cuda" : "cpu");
  if (device) {
    info.set_device_name(device->name);
    info.set_device_memory_total(device->total_bytes);
    info.set_device_memory_free(device->free_bytes);
  }
  info.set_worker_threads(config_.worker_threads);
  info.set_max_running_jobs(config_.max_running_jobs);
  *info.mutable_started_at() = TimeUtil::MillisecondsToTimestamp(started_unix_ms_);
  std::lock_guard lock(mu_);
  info.set_device_memory_reserved(reserved_device_bytes());
  for (const auto& [id, e] : jobs_) {
    const v1::JobState s = e->job.state();
    info.set_jobs_running(info.jobs_running() + (s == v1::JOB_STATE_RUNNING ? 1 : 0));
    info.set_jobs_queued(info.jobs_queued() + (s == v1::JOB_STATE_QUEUED ? 1 : 0));
    info.set_jobs_paused(info.jobs_paused() + (s == v1::JOB_STATE_PAUSED ? 1 : 0));
  }
  info.set_jobs_total(static_cast<int>(jobs_.size()));
  return info;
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
