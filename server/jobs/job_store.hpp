// Durable state of every job evod has accepted, one directory per job:
//
//   STATE_DIR/jobs/job-000042/
//     job.pb         the Job record (binary protobuf), replaced atomically on every state change
//     history.pb     one length-delimited GenerationReport per generation, appended; fsynced
//                    before each checkpoint, so reports up to the checkpoint are durable
//     checkpoint.bin the engine state at the last checkpoint (kernels/es/checkpoint.hpp), atomic; a
//                    succeeded job keeps its final one, from which ExtendJob continues
//     champions/G.json  the champion file as of generation G (every checkpoint_every generations at
//                    which it changed, and at the end)
//   STATE_DIR/trash/     deleted jobs' directories, each moved here in one rename, then removed
//   STATE_DIR/last-id    the highest job number handed out, once a deletion could hide it
//
// Recovery trusts the checkpoint: history beyond it and champions after it are dropped, and the
// job recomputes those generations, which determinism makes identical.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "es/engine.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"

namespace evo::store {

// A job as found on disk by recover().
struct StoredJob {
  v1::Job job;
  std::vector<v1::GenerationReport> history;  // generations 0 .. checkpoint, or empty
  std::int64_t checkpoint_generation = -1;    // of the usable checkpoint; -1: none (start afresh)
};

// The state directory.
class JobStore {
 public:
  // Opens (creating) `dir`; fails when it cannot be written.
  static Expected<std::unique_ptr<JobStore>> open(const std::string& dir);

  // Every job in the directory, oldest first, cut back to its last checkpoint (see above).
  // A job whose files are unreadable is returned FAILED with the reason, never dropped. What a
  // deletion left in the trash is removed first.
  Expected<std::vector<StoredJob>> recover();

  // A fresh id, one more than any the directory has held, deleted jobs included.
  std::string next_id();

  // Creates the job's directory and writes its first record.
  Status create(const v1::Job& job);
  // Replaces the job's record.
  Status save_job(const v1::Job& job);
  // Appends one generation report (not yet fsynced).
  Status append_report(const std::string& id, const v1::GenerationReport& report);
  // Makes the reports durable, then writes the checkpoint atomically.
  Status save_checkpoint(const std::string& id, const es::Snapshot& snapshot);
  // The checkpoint a job's next run restores.
  Expected<es::Snapshot> load_checkpoint(const std::string& id) const;
  // Makes the reports durable (before the record of a job's end is saved).
  Status sync_history(const std::string& id);
  // Removes the checkpoint of a job whose final record has been saved.
  Status drop_checkpoint(const std::string& id);
  bool has_checkpoint(const std::string& id) const;
  // Deletes a job in one step that a crash cannot tear: its directory is renamed into the trash
  // (and the rename fsynced), after which recover() no longer finds it; an error means that the
  // job is still whole where it was. remove_trashed() then frees its files.
  Status trash(const std::string& id);
  Status remove_trashed(const std::string& id);
  // Writes the champion file as of generation `as_of`.
  Status save_champion(const std::string& id, std::int64_t as_of, const std::string& bytes);
  // The latest champion file at or before `as_of` (unset: the latest), and its generation.
  Expected<std::pair<std::int64_t, std::string>> load_champion(const std::string& id,
                                                               std::optional<std::int64_t> as_of) const;

 private:
  explicit JobStore(std::string dir) : dir_(std::move(dir)) {}
  std::string job_dir(const std::string& id) const { return dir_ + "/jobs/" + id; }
  std::string trash_dir() const { return dir_ + "/trash"; }
  Expected<StoredJob> recover_one(const std::string& id);

  std::string dir_;
  std::int64_t last_id_ = 0;
};

// The id of job number n: "job-000042".
std::string job_id(std::int64_t n);

// Orders ids by job number (job-999999 before job-1000000), i.e. by submission.
struct IdOrder {
  bool operator()(const std::string& a, const std::string& b) const {
    return a.size() != b.size() ? a.size() < b.size() : a < b;
  }
};

}  // namespace evo::store
