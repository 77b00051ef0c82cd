#include "jobs/job_store.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>

#include <spdlog/spdlog.h>
#include "es/checkpoint.hpp"
#include "evo/atomic_file.hpp"
#include "evo/v1/job_state.hpp"

namespace evo::store {
namespace {

namespace fs = std::filesystem;

constexpr char kJobFile[] = "/job.pb";
constexpr char kHistoryFile[] = "/history.pb";
constexpr char kCheckpointFile[] = "/checkpoint.bin";
constexpr char kChampionsDir[] = "/champions";
constexpr char kLastIdFile[] = "/last-id";

Status io_error(const std::string& what, const std::string& path) {
  return unavailable(what + " " + path + ": " + std::strerror(errno));
}

using v1::is_final;

// history.pb frames: a 4-byte little-endian length, then that many bytes of a GenerationReport
std::string frame(const v1::GenerationReport& r) {
  const std::string body = r.SerializeAsString();
  const auto n = static_cast<std::uint32_t>(body.size());
  std::string out(4, '\0');
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xffu);
  return out + body;
}

// the complete frames of `bytes`; a torn last frame (crash mid-append) is dropped
std::vector<v1::GenerationReport> unframe(const std::string& bytes) {
  std::vector<v1::GenerationReport> reports;
  std::size_t at = 0;
  while (at + 4 <= bytes.size()) {
    std::uint32_t n = 0;
    for (int i = 0; i < 4; ++i) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + i])) << (8 * i);
    if (at + 4 + n > bytes.size()) break;
    v1::GenerationReport r;
    if (!r.ParseFromArray(bytes.data() + at + 4, static_cast<int>(n))) break;
    reports.push_back(std::move(r));
    at += 4 + n;
  }
  return reports;
}

Status sync_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return errno == ENOENT ? Status::ok() : io_error("cannot open", path);
  const int rc = ::fsync(fd);
  ::close(fd);
  return rc == 0 ? Status::ok() : io_error("cannot fsync", path);
}

std::string champion_name(std::int64_t as_of) { return fmt::format("{:012}.json", as_of); }

// generations of the champion files of a job, ascending; other names are not ours and are skipped
std::vector<std::int64_t> champion_generations(const std::string& dir) {
  std::vector<std::int64_t> gens;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    std::int64_t g = 0;
    if (name.size() == 17 && name.ends_with(".json") &&
        std::from_chars(name.data(), name.data() + 12, g).ptr == name.data() + 12) {
      gens.push_back(g);
    }
  }
  std::sort(gens.begin(), gens.end());
  return gens;
}

}  // namespace

std::string job_id(std::int64_t n) { return fmt::format("job-{:06}", n); }

Expected<std::unique_ptr<JobStore>> JobStore::open(const std::string& dir) {
  std::error_code ec;
  for (const char* sub : {"/jobs", "/trash"}) {
    fs::create_directories(dir + sub, ec);
    if (ec) return unavailable("cannot create the state directory " + dir + sub + ": " + ec.message());
  }
  if (::access((dir + "/jobs").c_str(), W_OK) != 0) return io_error("cannot write the state directory", dir);
  return std::unique_ptr<JobStore>(new JobStore(dir));
}

std::string JobStore::next_id() { return job_id(++last_id_); }

Expected<std::vector<StoredJob>> JobStore::recover() {
  // a deletion that a crash interrupted: the job had left jobs/ already, its files go now
  std::vector<std::string> trashed;
  std::error_code trash_ec;
  for (const auto& entry : fs::directory_iterator(trash_dir(), trash_ec)) {
    trashed.push_back(entry.path().filename().string());
  }
  for (const auto& name : trashed) {
    if (Status s = remove_trashed(name); !s.is_ok()) spdlog::warn("{}", s.message());
  }
  if (auto last = read_file(dir_ + kLastIdFile)) last_id_ = std::atoll(last->c_str());
  std::vector<std::string> ids;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir_ + "/jobs", ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || !name.starts_with("job-")) continue;
    ids.push_back(name);
    last_id_ = std::max<std::int64_t>(last_id_, std::atoll(name.c_str() + 4));
  }
  if (ec) return unavailable("cannot list " + dir_ + "/jobs: " + ec.message());
  std::sort(ids.begin(), ids.end(), IdOrder{});
  std::vector<StoredJob> jobs;
  for (const auto& id : ids) {
    // a directory without a record is a submission that crashed before it was accepted
    if (!fs::exists(job_dir(id) + kJobFile)) {
      fs::remove_all(job_dir(id), ec);
      continue;
    }
    auto one = recover_one(id);
    if (!one) {
      spdlog::error("{}: cannot be recovered, listed FAILED: {}", id, one.status().message());
      StoredJob broken;
      broken.job.set_id(id);
      broken.job.set_state(v1::JOB_STATE_FAILED);
      broken.job.set_message("evod could not recover this job: " + one.status().message());
      broken.job.set_generation(-1);
      broken.job.set_checkpoint_generation(-1);
      jobs.push_back(std::move(broken));
      continue;
    }
    jobs.push_back(std::move(*one));
  }
  return jobs;
}

Expected<StoredJob> JobStore::recover_one(const std::string& id) {
  const std::string dir = job_dir(id);
  StoredJob stored;
  auto record = read_file(dir + kJobFile);
  if (!record) return record.status();
  // an empty file parses as a record of nothing, which would list the job under id ""
  if (record->empty() || !stored.job.ParseFromString(*record)) {
    return internal_error(dir + kJobFile + " is not a Job record (" + std::to_string(record->size()) + " bytes)");
  }
  if (stored.job.id() != id) {
    return internal_error(dir + kJobFile + " is the record of \"" + stored.job.id() + "\", not of " + id);
  }
  auto history = read_file(dir + kHistoryFile);
  std::vector<v1::GenerationReport> reports = history ? unframe(*history) : std::vector<v1::GenerationReport>{};
  if (is_final(stored.job.state())) {
    const auto kept = static_cast<std::int64_t>(reports.size());
    const std::int64_t generations = stored.job.generation() + 1;
    if (kept < generations) {
      const std::string lost =
          fmt::format("history.pb lost reports: {} of its {} generations are kept", kept, generations);
      spdlog::warn("{}: {}", id, lost);
      if (stored.job.message().find(lost) == std::string::npos)
        stored.job.set_message(stored.job.message() + "; " + lost);
    }
    stored.history = std::move(reports);
    return stored;
  }

  // a live job continues from its checkpoint; anything later is recomputed
  std::int64_t resume_after = -1;
  if (fs::exists(dir + kCheckpointFile)) {
    auto snapshot = es::read_checkpoint(dir + kCheckpointFile);
    if (snapshot) {
      resume_after = snapshot->generation;
    } else {
      spdlog::warn("{}: checkpoint unusable, the job starts again from generation 0: {}", id,
                   snapshot.status().message());
    }
  }
  for (auto& r : reports) {
    if (r.generation() > resume_after) break;
    if (r.generation() != static_cast<std::int64_t>(stored.history.size())) {
      return internal_error(dir + kHistoryFile + " skips from generation " + std::to_string(stored.history.size()) +
                            " to " + std::to_string(r.generation()));
    }
    stored.history.push_back(std::move(r));
  }
  if (static_cast<std::int64_t>(stored.history.size()) != resume_after + 1) {
    return internal_error(dir + kHistoryFile + " holds " + std::to_string(stored.history.size()) +
                          " generations, fewer than its checkpoint at generation " + std::to_string(resume_after) +
                          " needs");
  }
  stored.checkpoint_generation = resume_after;
  std::string kept;
  for (const auto& r : stored.history) kept += frame(r);
  EVO_RETURN_IF_ERROR(write_file_atomically(dir + kHistoryFile, kept));
  for (const std::int64_t g : champion_generations(dir + kChampionsDir)) {
    if (g > resume_after) fs::remove(dir + kChampionsDir + "/" + champion_name(g));
  }
  return stored;
}

Status JobStore::create(const v1::Job& job) {
  const std::string dir = job_dir(job.id());
  std::error_code ec;
  fs::create_directories(dir + kChampionsDir, ec);
  if (ec) return unavailable("cannot create " + dir + ": " + ec.message());
  Status s = save_job(job);
  if (s.is_ok()) s = sync_file(dir_ + "/jobs");  // the new directory's entry survives a power loss
  if (!s.is_ok()) fs::remove_all(dir, ec);       // nothing half-written for a job that was not accepted
  return s;
}

Status JobStore::save_job(const v1::Job& job) {
  return write_file_atomically(job_dir(job.id()) + kJobFile, job.SerializeAsString());
}

Status JobStore::append_report(const std::string& id, const v1::GenerationReport& report) {
  const std::string path = job_dir(id) + kHistoryFile;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return io_error("cannot open", path);
  const std::string bytes = frame(report);
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const Status s = io_error("cannot stat", path);
    ::close(fd);
    return s;
  }
  // a short write (a full disk, a file size limit) is carried on until write says why it stops,
  // and what it wrote is cut off again, so that the history never ends in part of a frame
  Status s = write_all(fd, bytes, path);
  if (!s.is_ok() && ::ftruncate(fd, st.st_size) != 0) {
    s = Status(s.code(), s.message() + "; cannot cut it back to " + std::to_string(st.st_size) +
                             " bytes: " + std::strerror(errno));
  }
  ::close(fd);
  return s;
}

Status JobStore::save_checkpoint(const std::string& id, const es::Snapshot& snapshot) {
  EVO_RETURN_IF_ERROR(sync_file(job_dir(id) + kHistoryFile));
  return es::write_checkpoint(job_dir(id) + kCheckpointFile, snapshot);
}

Expected<es::Snapshot> JobStore::load_checkpoint(const std::string& id) const {
  return es::read_checkpoint(job_dir(id) + kCheckpointFile);
}

Status JobStore::sync_history(const std::string& id) { return sync_file(job_dir(id) + kHistoryFile); }

bool JobStore::has_checkpoint(const std::string& id) const {
  std::error_code ec;
  return fs::is_regular_file(job_dir(id) + kCheckpointFile, ec);
}

Status JobStore::drop_checkpoint(const std::string& id) {
  std::error_code ec;
  fs::remove(job_dir(id) + kCheckpointFile, ec);
  return ec ? unavailable("cannot remove " + job_dir(id) + kCheckpointFile + ": " + ec.message()) : Status::ok();
}

Status JobStore::trash(const std::string& id) {
  // the newest job's number must survive its directory, so that no later job takes its id
  EVO_RETURN_IF_ERROR(write_file_atomically(dir_ + kLastIdFile, std::to_string(last_id_)));
  const std::string to = trash_dir() + "/" + id;
  std::error_code ec;
  fs::remove_all(to, ec);  // nothing is there unless an earlier removal of this id failed
  if (::rename(job_dir(id).c_str(), to.c_str()) != 0) return io_error("cannot move " + job_dir(id) + " to", to);
  // moved: the job is gone for this evod; should the rename not reach the disk, a power loss brings it back whole
  if (Status s = sync_file(dir_ + "/jobs"); !s.is_ok()) spdlog::warn("{}: {}", id, s.message());
  return Status::ok();
}

Status JobStore::remove_trashed(const std::string& id) {
  std::error_code ec;
  fs::remove_all(trash_dir() + "/" + id, ec);
  return ec ? unavailable("cannot remove " + trash_dir() + "/" + id + ": " + ec.message()) : Status::ok();
}

Status JobStore::save_champion(const std::string& id, std::int64_t as_of, const std::string& bytes) {
  return write_file_atomically(job_dir(id) + kChampionsDir + "/" + champion_name(as_of), bytes);
}

Expected<std::pair<std::int64_t, std::string>> JobStore::load_champion(const std::string& id,
                                                                       std::optional<std::int64_t> as_of) const {
  const std::string dir = job_dir(id) + kChampionsDir;
  std::optional<std::int64_t> pick;
  for (const std::int64_t g : champion_generations(dir)) {
    if (!as_of || g <= *as_of) pick = g;
  }
  if (!pick) {
    return failed_precondition(as_of ? id + " has no champion kept at or before generation " + std::to_string(*as_of)
                                     : id + " has no champion yet");
  }
  auto bytes = read_file(dir + "/" + champion_name(*pick));
  if (!bytes) return bytes.status();
  return std::make_pair(*pick, std::move(*bytes));
}

}  // namespace evo::store
