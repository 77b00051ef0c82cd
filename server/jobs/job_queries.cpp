// The job manager's queries: records, lists, history, champions and the server's information.
#include "jobs/job_manager.hpp"

#include <algorithm>

#include "es/engine.hpp"
#include "evo/champion.hpp"
#include "evo/sha256.hpp"
#include "gpu/device_info.hpp"
#include "jobs/job_entry.hpp"

namespace evo::jobs {

namespace {

constexpr int kDefaultPageSize = 100;
constexpr int kMaxPageSize = 1000;
constexpr int kMaxHistoryReports = 100000;
constexpr int kDefaultHistoryReports = 10000;  // about 1 MB, under gRPC's default 4 MiB message limit

}  // namespace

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
    const bool archival_matches = request.archived() == v1::ListJobsRequest::ARCHIVED_INCLUDED ||
                                  job.archived() == (request.archived() == v1::ListJobsRequest::ARCHIVED_ONLY);
    if (!archival_matches) continue;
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
  v1::GetHistoryResponse response;
  response.set_history_incomplete(size < (*found)->job.generation() + 1);
  const std::int64_t from = std::min(request.from_generation(), size);
  const std::int64_t to = std::min(size, from + most);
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
  if (!stored) {
    std::lock_guard lock(mu_);
    auto found = find(id);  // deleted meanwhile: say so, not that it has no champion
    return found ? stored.status() : found.status();
  }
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

}  // namespace evo::jobs
