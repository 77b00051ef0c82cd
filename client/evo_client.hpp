// The client library of evod: the channel and its calls, the table from gRPC status to evoctl
// exit code, job files, presets and submit flags, and verified champion downloads.
//
// Everything here is usable without a terminal (evoctl, the dashboard's server side, tests).
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "evo/command_line.hpp"
#include "evo/robot.hpp"
#include "evo/spec_flags.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.grpc.pb.h"
#include "evo/v1/job_state.hpp"

namespace evo::client {

// --- where the server is ---

// The address evoctl talks to when neither --server nor EVO_SERVER says otherwise.
inline constexpr char kDefaultServer[] = "127.0.0.1:7433";

// The server address: `flag` when non-empty, else $EVO_SERVER when set and non-empty, else kDefaultServer.
std::string server_address(const std::string& flag);

// How a broken WatchJob stream is reconnected: `attempts` tries in a row, waiting `first_delay`,
// then twice as long each time up to `max_delay`; a received event resets the count.
struct RetryPolicy {
  int attempts = 8;
  std::chrono::milliseconds first_delay{250};
  std::chrono::milliseconds max_delay{5000};
};

// What a watch hands to its caller.
struct WatchCallbacks {
  // Every event, in stream order, without repeats across reconnections.
  std::function<void(const v1::WatchJobEvent&)> on_event;
  // Called before reconnect attempt `attempt` (1-based) after the stream broke with `status`.
  std::function<void(const grpc::Status& status, int attempt)> on_reconnect;
};

// Ends a watch_job() from another thread: its stream is cancelled, a wait to reconnect is cut short, and
// watch_job returns CANCELLED. stop() may come before, during or after the watch; once stopped, it stays so.
class WatchStop {
 public:
  void stop();
  bool stopped() const;

 private:
  friend class Client;
  // the watch's calls: the context of its stream in flight (null between streams), and its waits
  bool open(grpc::ClientContext* context);  // false: stopped already
  void close();
  bool wait(std::chrono::milliseconds delay);  // false: stopped during the wait

  mutable std::mutex mutex_;
  std::condition_variable stopped_cv_;
  grpc::ClientContext* context_ = nullptr;
  bool stopped_ = false;
};

// A connection to one evod: an insecure channel, connected lazily, and the Evo stub.
class Client {
 public:
  Client(std::string address, std::shared_ptr<grpc::Channel> channel);

  // Unary calls fail with DEADLINE_EXCEEDED after this long.
  static constexpr std::chrono::seconds kCallTimeout{30};

  const std::string& address() const { return address_; }
  v1::Evo::Stub& stub() { return *stub_; }

  // One call each of the unary RPCs of the same names.
  grpc::Status submit_job(const v1::JobSpec& spec, v1::Job* job);
  grpc::Status get_job(const std::string& id, v1::Job* job);
  grpc::Status cancel_job(const std::string& id, v1::Job* job);
  grpc::Status pause_job(const std::string& id, v1::Job* job);
  grpc::Status resume_job(const std::string& id, v1::Job* job);
  grpc::Status extend_job(const v1::ExtendJobRequest& request, v1::Job* job);
  grpc::Status delete_job(const std::string& id, v1::Job* job);
  grpc::Status archive_job(const std::string& id, bool archived, v1::Job* job);
  grpc::Status update_job_labels(const v1::UpdateJobLabelsRequest& request, v1::Job* job);
  grpc::Status get_server_info(v1::ServerInfo* info);

  // ListJobs; with `all_pages`, follows next_page_token and returns every page's jobs in one response.
  grpc::Status list_jobs(const v1::ListJobsRequest& request, bool all_pages, v1::ListJobsResponse* response);

  // Every stored report from `from_generation` on, following more_available, in one response.
  grpc::Status get_history(const std::string& id, std::int64_t from_generation, v1::GetHistoryResponse* response);

  // WatchJob from `from_generation` until the stream ends after a final state. When the stream breaks
  // (UNAVAILABLE, or an end before any final state) it reconnects from the generation after the last
  // report seen; returns the status of the last attempt (OK when the job reached a final state), or
  // CANCELLED once `stop` (when given) is stopped.
  grpc::Status watch_job(const std::string& id, std::int64_t from_generation, const WatchCallbacks& callbacks,
                         const RetryPolicy& retry = {}, WatchStop* stop = nullptr);

  // DownloadChampion: the header goes to `header`, then each chunk of the file to `on_data`;
  // when `on_data` returns false the stream is cancelled and CANCELLED is returned.
  grpc::Status download_champion(const v1::DownloadChampionRequest& request, v1::ChampionHeader* header,
                                 const std::function<bool(std::string_view data)>& on_data);

 private:
  // one call that names a job and answers with its record (get, cancel, pause, resume, delete)
  using JobMethod = grpc::Status (v1::Evo::StubInterface::*)(grpc::ClientContext*, const v1::JobRequest&, v1::Job*);
  grpc::Status job_call(JobMethod method, const std::string& id, v1::Job* job);

  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Evo::Stub> stub_;
};

// Opens an insecure channel to `address` (host:port) and its stub; nothing is sent until the first call.
Client connect(const std::string& address);

// --- errors and exit codes ---

// evoctl's exit codes.
inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;                // anything else, or a local error (file I/O, checksum mismatch)
inline constexpr int kExitUsage = evo::kExitUsage;  // bad command line or job file, INVALID_ARGUMENT, OUT_OF_RANGE
inline constexpr int kExitNotFound = 3;             // NOT_FOUND
inline constexpr int kExitFailedPrecondition = 4;   // FAILED_PRECONDITION: the job's state does not allow it
inline constexpr int kExitUnavailable = 5;          // UNAVAILABLE, DEADLINE_EXCEEDED: the server is not reachable
inline constexpr int kExitResourceExhausted = 6;    // RESOURCE_EXHAUSTED: the job can never fit the server
inline constexpr int kExitCancelled = 7;            // watch: the job ended CANCELLED

// What evoctl does with one gRPC status code: its exit code, and what to tell the user to do.
struct StatusClass {
  int exit_code;
  const char* hint;  // empty when there is no obvious next step; "%s" stands for the server address
};

// The row of the status table for `code`.
StatusClass classify(grpc::StatusCode code);

// The exit code of a failed (or successful) call.
int exit_code(const grpc::Status& status);

// The exit code of a local error: 2 for bad input (kInvalidArgument), else 1.
int exit_code(const Status& status);

// The canonical name of a gRPC status code, e.g. "NOT_FOUND".
const char* status_code_name(grpc::StatusCode code);

// What evoctl prints for a failed call: "evoctl: CODE: message", then "evoctl: <hint>" on its own line
// where there is one (`hint` replaces the table's when non-empty).
std::string error_text(const grpc::Status& status, const std::string& address, const std::string& hint = "");

// What evoctl prints for a local error: "evoctl: message".
std::string error_text(const Status& status);

// --- job specs: files, robots, presets, flags ---

// Parses a job file's text: protobuf's JSON mapping of evo.v1.JobSpec (field names as in the proto or
// lowerCamelCase), after a UTF-8 byte order mark if it starts with one; an unknown field, and a key
// given twice in one object, is an error that names it.
Expected<v1::JobSpec> parse_job_json(std::string_view json);

// The most bytes a job file may have: room for the longest robot file's text, JSON-escaped.
inline constexpr std::size_t kMaxJobFileBytes = 4 * kMaxRobotFileBytes;

// Reads and parses a job file (a regular file of at most kMaxJobFileBytes); a walk.robot that names a path
// (is_robot_path) is resolved against the job file's directory and its text read into walk.robot_file (evo::set_robot).
Expected<v1::JobSpec> load_job_file(const std::string& path);

// The names `preset()` knows, in the order the help lists them.
std::vector<std::string> preset_names();

// The text of a preset's job file (client/presets/NAME.json, compiled in), or nullopt for another name.
std::optional<std::string_view> preset_job_file(std::string_view name);

// A named job spec: its job file parsed; an unknown name is an error that lists the known ones.
Expected<v1::JobSpec> preset(std::string_view name);

// The spec `evoctl submit` sends: the job file or the preset (at most one of them; neither: an empty
// spec), then the flags on top (SpecFlags::apply, which refuses a field that the job would not read).
Expected<v1::JobSpec> build_job_spec(const std::string& job_file, const std::string& preset_name,
                                     const SpecFlags& flags);

// --- job states ---

// The lower-case short name of a state, and whether it is final (proto/evo/v1/job_state.hpp).
using v1::is_final;
using v1::state_name;

// Parses a state: its short name or its enum name, in any case ("running", "JOB_STATE_RUNNING").
Expected<v1::JobState> parse_state(std::string_view text);

// --- JSON output ---

// A message in protobuf's JSON mapping on one line, with the proto's field names and zero values shown.
std::string to_json(const google::protobuf::Message& message);

// --- champion files ---

// Checks downloaded champion bytes against their header: the size and the SHA-256; a mismatch is an error
// that says both values.
Status verify_champion(const v1::ChampionHeader& header, std::string_view bytes);

// Downloads a champion and writes it to `path` once verify_champion() accepts it, atomically
// (evo::write_file_atomically: temporary, fsync, rename); on any failure `path` is left as it was.
// `local` receives a local failure (mismatch, file I/O), the return value the server's status.
grpc::Status save_champion(Client& client, const v1::DownloadChampionRequest& request, const std::string& path,
                           v1::ChampionHeader* header, Status* local);

}  // namespace evo::client
