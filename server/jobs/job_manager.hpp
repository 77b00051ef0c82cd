// The job manager: every job evod holds, its queue, its runs, its watchers and its storage.
//
// RPC handlers make one call here each; nothing here knows gRPC (errors are evo::Status, the
// records are the evo.v1 messages, which double as the stored form). Jobs run on their own
// threads, up to max_running_jobs at once, admitted in submission order once the device (or host)
// has room for their state. Every accepted job is in the store before submit() returns, and
// open() recovers every job of a state directory: finished ones as they were, live ones queued to
// continue from their last checkpoint.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"
#include "gpu/device_info.hpp"
#include "jobs/job_runner.hpp"
#include "jobs/job_store.hpp"

namespace evo::jobs {

// How evod runs jobs.
struct ManagerConfig {
  std::string state_dir;            // job records, history, checkpoints, champions
  int max_running_jobs = 2;         // jobs that run at once; the rest wait in the queue
  int worker_threads = 0;           // CPU threads a job gets unless its spec says otherwise; 0: one per core
  int checkpoint_every = 10;        // generations between checkpoints...
  double checkpoint_seconds = 5.0;  // ...and at least this much running time, s
};

// A champion file ready to send.
struct ChampionFile {
  v1::ChampionHeader header;
  std::string bytes;
};

class JobManager;
struct JobEntry;  // a job's record, history and run (job_entry.hpp)

// One watcher's cursor over a job's events (see WatchJob in the proto).
class JobWatch {
 public:
  // The next event if one is ready. Otherwise nothing, and `wake` will be called once, from
  // another thread, when one may be (it may call next() again).
  std::optional<v1::WatchJobEvent> next(std::function<void()> wake);
  // Whether the stream is complete: the final-state record has been returned, or the job was
  // deleted (end_status() says so).
  bool finished() const { return finished_; }
  // How the stream ends once finished(): OK, or NOT_FOUND when the job was deleted.
  const Status& end_status() const { return end_status_; }

 private:
  friend class JobManager;
  JobWatch(std::shared_ptr<JobEntry> entry, std::int64_t from_generation)
      : entry_(std::move(entry)), next_generation_(from_generation) {}

  std::shared_ptr<JobEntry> entry_;
  std::int64_t next_generation_;
  std::uint64_t version_seen_ = 0;
  bool sent_record_ = false;
  bool finished_ = false;
  Status end_status_;
};

class JobManager {
 public:
  // Opens the state directory and recovers its jobs; queued ones start at once.
  static Expected<std::unique_ptr<JobManager>> open(const ManagerConfig& config);
  ~JobManager();  // shutdown()
  JobManager(const JobManager&) = delete;
  JobManager& operator=(const JobManager&) = delete;

  // Validates, stores and queues a job.
  Expected<v1::Job> submit(const v1::JobSpec& spec);
  Expected<v1::Job> get(const std::string& id) const;
  Expected<v1::ListJobsResponse> list(const v1::ListJobsRequest& request) const;
  // Cancel and pause take effect at once for a queued (or paused) job, after the current
  // generation for a running one: the returned record then says so in its message.
  Expected<v1::Job> cancel(const std::string& id);
  Expected<v1::Job> pause(const std::string& id);
  Expected<v1::Job> resume(const std::string& id);
  // Queues a succeeded job to continue from its final state under a larger budget (ExtendJob).
  Expected<v1::Job> extend(const v1::ExtendJobRequest& request);
  // Deletes a finished job with its files (JobStore::trash) and returns its last record; its
  // watchers' streams end with NOT_FOUND.
  Expected<v1::Job> remove(const std::string& id);
  // Archives a finished job or takes it out of the archive; durable in its record.
  Expected<v1::Job> archive(const std::string& id, bool archived);
  // Sets and removes labels of a job in any state, checked as at submission; durable in its record.
  Expected<v1::Job> update_labels(const v1::UpdateJobLabelsRequest& request);
  Expected<v1::GetHistoryResponse> history(const v1::GetHistoryRequest& request) const;
  Expected<ChampionFile> champion(const std::string& id, std::optional<std::int64_t> generation) const;
  Expected<std::unique_ptr<JobWatch>> watch(const std::string& id, std::int64_t from_generation);
  v1::ServerInfo info() const;

  // Stops accepting jobs; running jobs stop after their current generation with a checkpoint
  // and stay live in the store, so the next evod continues them. Returns once all have stopped.
  void shutdown();

 private:
  using Entry = JobEntry;
  class Hooks;
  // wakes the watchers of whatever changed in its scope, after the scope's lock is released
  struct WakeWatchers {
    explicit WakeWatchers(JobManager& m) : m(m) {}
    ~WakeWatchers() { m.wake_watchers(); }
    JobManager& m;
  };

  JobManager(const ManagerConfig& config, std::unique_ptr<store::JobStore> store);
  Expected<std::shared_ptr<Entry>> find(const std::string& id) const;  // mu_ held
  void schedule();                                                     // mu_ held
  bool start(const std::shared_ptr<Entry>& entry);                     // mu_ held; false: no thread could start
  void run(std::shared_ptr<Entry> entry);                              // a job's thread
  void take_wakes(Entry& entry);    // mu_ held: the entry's watchers are woken by the next wake_watchers()
  void changed(Entry& entry);       // mu_ held: the record changed (version bump), wake its watchers
  void wake_watchers();             // mu_ not held: calls the wakes taken so far
  Status save(const Entry& entry);  // mu_ held
  bool admit(const Entry& entry, const std::optional<gpu::DeviceInfo>& device,
             std::string& waiting_for) const;   // mu_ held
  std::uint64_t reserved_device_bytes() const;  // mu_ held: by running jobs

  ManagerConfig config_;
  std::unique_ptr<store::JobStore> store_;
  mutable std::mutex mu_;
  std::condition_variable stopped_;                                     // signalled when a run ends
  std::map<std::string, std::shared_ptr<Entry>, store::IdOrder> jobs_;  // by id, which sorts by submission
  std::vector<std::function<void()>> deferred_wakes_;                   // called outside mu_, since they call back in
  int active_runs_ = 0;
  bool shutting_down_ = false;
  std::int64_t started_unix_ms_ = 0;
};

}  // namespace evo::jobs
