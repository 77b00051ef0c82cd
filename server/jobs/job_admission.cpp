// The job manager's admission and scheduling: which queued jobs start, in submission order, when
// the device (or host) has room for them.
#include "jobs/job_manager.hpp"

#include <optional>
#include <string>
#include <system_error>
#include <thread>

#include "gpu/device_info.hpp"
#include "jobs/job_entry.hpp"

namespace evo::jobs {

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
  // counted on disk before the run starts: recovery quarantines a job whose runs keep dying with evod
  entry->job.set_starts_without_progress(entry->job.starts_without_progress() + 1);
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
    entry->job.set_starts_without_progress(entry->job.starts_without_progress() - 1);
    entry->job.set_message(std::string("evod could not start a thread for it, retried at the next change: ") +
                           e.what());
    save(*entry).is_ok();
    changed(*entry);
    return false;
  }
}

}  // namespace evo::jobs
