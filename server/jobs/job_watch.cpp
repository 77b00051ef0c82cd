// The job manager's watchers: the cursor over a job's events and the wakes that move it on.
#include "jobs/job_manager.hpp"

#include "jobs/job_entry.hpp"

namespace evo::jobs {

std::optional<v1::WatchJobEvent> JobWatch::next(std::function<void()> wake) {
  JobEntry& e = *entry_;
  std::lock_guard lock(e.watch_mu);
  if (e.deleted) {
    finished_ = true;
    end_status_ = Status(StatusCode::kNotFound, e.published.id() + " was deleted");
    return std::nullopt;
  }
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

}  // namespace evo::jobs
