#include "evo_client.hpp"

#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <optional>
#include <set>
#include <thread>
#include <utility>

#include "evo/atomic_file.hpp"
#include "evo/robot.hpp"
#include "evo/sha256.hpp"

namespace evo::client {
namespace {

// the whole text of a regular file of at most `max_bytes`, or why it could not be read, naming what the file is for
Expected<std::string> read_text(const std::filesystem::path& path, const std::string& what, std::size_t max_bytes) {
  auto text = read_file(path.string(), max_bytes);
  if (!text) return Status(text.status().code(), what + ": " + text.status().message());
  return text;
}

constexpr std::string_view kUtf8ByteOrderMark = "\xef\xbb\xbf";

// the dotted path ("walk.hidden") of the first key that an object of `json` gives twice, which
// protobuf's JSON parser lets the last one win for a field without presence ("task", a label) and
// words obscurely for the others; nothing when there is none
std::optional<std::string> duplicate_key(std::string_view json) {
  using Event = nlohmann::json::parse_event_t;
  std::vector<std::set<std::string>> keys;  // of each open object or array (arrays have none)
  std::vector<std::string> path;            // the key that each open object or array is the value of
  std::string key;
  std::optional<std::string> duplicate;
  const auto visit = [&](int, Event event, nlohmann::json& parsed) {
    switch (event) {
      case Event::object_start:
      case Event::array_start:
        keys.emplace_back();
        path.push_back(std::move(key));
        key.clear();
        break;
      case Event::object_end:
      case Event::array_end:
        keys.pop_back();
        path.pop_back();
        break;
      case Event::key:
        key = parsed.get<std::string>();
        if (!keys.back().insert(key).second && !duplicate) {
          std::string dotted;
          for (const std::string& part : path) dotted += part.empty() ? "" : part + ".";
          duplicate = dotted + key;
        }
        break;
      default:
        break;
    }
    return true;
  };
  // only the keys matter: protobuf's parser reads the values
  const nlohmann::json unused = nlohmann::json::parse(json.begin(), json.end(), visit, /*allow_exceptions=*/false);
  return duplicate;
}

std::string upper(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::toupper(c); });
  return out;
}

// a context for one unary call, which ends with DEADLINE_EXCEEDED when the server does not answer
void set_call_deadline(grpc::ClientContext* context) {
  context->set_deadline(std::chrono::system_clock::now() + Client::kCallTimeout);
}

}  // namespace

// --- where the server is ---

std::string server_address(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* env = std::getenv("EVO_SERVER"); env != nullptr && *env != '\0') return env;
  return kDefaultServer;
}

Client::Client(std::string address, std::shared_ptr<grpc::Channel> channel)
    : address_(std::move(address)), channel_(std::move(channel)), stub_(v1::Evo::NewStub(channel_)) {}

Client connect(const std::string& address) {
  // a page of jobs carries their specs, robot files included: no cap on what the client accepts
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  return Client(address, grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args));
}

grpc::Status Client::submit_job(const v1::JobSpec& spec, v1::Job* job) {
  grpc::ClientContext context;
  set_call_deadline(&context);
  return stub_->SubmitJob(&context, spec, job);
}

grpc::Status Client::job_call(JobMethod method, const std::string& id, v1::Job* job) {
  grpc::ClientContext context;
  set_call_deadline(&context);
  v1::JobRequest request;
  request.set_id(id);
  return (stub_.get()->*method)(&context, request, job);
}

grpc::Status Client::get_job(const std::string& id, v1::Job* job) {
  return job_call(&v1::Evo::StubInterface::GetJob, id, job);
}

grpc::Status Client::cancel_job(const std::string& id, v1::Job* job) {
  return job_call(&v1::Evo::StubInterface::CancelJob, id, job);
}

grpc::Status Client::pause_job(const std::string& id, v1::Job* job) {
  return job_call(&v1::Evo::StubInterface::PauseJob, id, job);
}

grpc::Status Client::resume_job(const std::string& id, v1::Job* job) {
  return job_call(&v1::Evo::StubInterface::ResumeJob, id, job);
}

grpc::Status Client::extend_job(const v1::ExtendJobRequest& request, v1::Job* job) {
  grpc::ClientContext context;
  set_call_deadline(&context);
  return stub_->ExtendJob(&context, request, job);
}

grpc::Status Client::delete_job(const std::string& id, v1::Job* job) {
  return job_call(&v1::Evo::StubInterface::DeleteJob, id, job);
}

grpc::Status Client::archive_job(const std::string& id, bool archived, v1::Job* job) {
  grpc::ClientContext context;
  set_call_deadline(&context);
  v1::ArchiveJobRequest request;
  request.set_id(id);
  request.set_archived(archived);
  return stub_->ArchiveJob(&context, request, job);
}

grpc::Status Client::update_job_labels(const v1::UpdateJobLabelsRequest& request, v1::Job* job) {
  grpc::ClientContext context;
  set_call_deadline(&context);
  return stub_->UpdateJobLabels(&context, request, job);
}

grpc::Status Client::get_server_info(v1::ServerInfo* info) {
  grpc::ClientContext context;
  set_call_deadline(&context);
  return stub_->GetServerInfo(&context, v1::GetServerInfoRequest(), info);
}

grpc::Status Client::list_jobs(const v1::ListJobsRequest& request, bool all_pages, v1::ListJobsResponse* response) {
  response->Clear();
  v1::ListJobsRequest page_request = request;
  for (;;) {
    grpc::ClientContext context;
    set_call_deadline(&context);
    v1::ListJobsResponse page;
    if (grpc::Status s = stub_->ListJobs(&context, page_request, &page); !s.ok()) return s;
    for (auto& job : *page.mutable_jobs()) response->add_jobs()->Swap(&job);
    response->set_next_page_token(page.next_page_token());
    if (!all_pages || page.next_page_token().empty()) return grpc::Status::OK;
    page_request.set_page_token(page.next_page_token());
  }
}

grpc::Status Client::get_history(const std::string& id, std::int64_t from_generation,
                                 v1::GetHistoryResponse* response) {
  response->Clear();
  v1::GetHistoryRequest request;
  request.set_id(id);
  request.set_from_generation(from_generation);
  for (;;) {
    grpc::ClientContext context;
    set_call_deadline(&context);
    v1::GetHistoryResponse page;
    if (grpc::Status s = stub_->GetHistory(&context, request, &page); !s.ok()) return s;
    for (auto& report : *page.mutable_reports()) response->add_reports()->Swap(&report);
    response->set_next_generation(page.next_generation());
    // a page that says there is more but moves nothing forward would loop for ever
    if (!page.more_available() || page.next_generation() <= request.from_generation()) return grpc::Status::OK;
    request.set_from_generation(page.next_generation());
  }
}

void WatchStop::stop() {
  std::lock_guard lock(mutex_);
  stopped_ = true;
  if (context_ != nullptr) context_->TryCancel();
  stopped_cv_.notify_all();
}

bool WatchStop::stopped() const {
  std::lock_guard lock(mutex_);
  return stopped_;
}

bool WatchStop::open(grpc::ClientContext* context) {
  std::lock_guard lock(mutex_);
  if (stopped_) return false;
  context_ = context;
  return true;
}

void WatchStop::close() {
  std::lock_guard lock(mutex_);
  context_ = nullptr;
}

bool WatchStop::wait(std::chrono::milliseconds delay) {
  std::unique_lock lock(mutex_);
  return !stopped_cv_.wait_for(lock, delay, [&] { return stopped_; });
}

grpc::Status Client::watch_job(const std::string& id, std::int64_t from_generation, const WatchCallbacks& callbacks,
                               const RetryPolicy& retry, WatchStop* stop) {
  const grpc::Status stopped(grpc::StatusCode::CANCELLED, "the watch of " + id + " was stopped");
  std::int64_t next = from_generation;  // the first report still wanted
  bool connected_once = false;          // a stream that never opened is not reconnected: the address is wrong
  bool final_seen = false;
  int failures = 0;
  auto delay = retry.first_delay;
  for (;;) {
    grpc::ClientContext context;
    if (stop != nullptr && !stop->open(&context)) return stopped;
    v1::WatchJobRequest request;
    request.set_id(id);
    request.set_from_generation(next);
    auto reader = stub_->WatchJob(&context, request);
    v1::WatchJobEvent event;
    bool progressed = false;
    while (reader->Read(&event)) {
      connected_once = true;
      if (event.has_report()) {
        // after a reconnection the server starts at `next`; anything older was delivered already
        if (event.report().generation() < next) continue;
        next = event.report().generation() + 1;
        progressed = true;
      } else if (event.has_job()) {
        final_seen = is_final(event.job().state());
      }
      if (callbacks.on_event) callbacks.on_event(event);
    }
    grpc::Status status = reader->Finish();
    if (stop != nullptr) stop->close();
    if (status.ok() && final_seen) return status;
    if (stop != nullptr && stop->stopped()) return stopped;

    // the stream broke: the server went away, or it ended the stream before the job did
    const bool broken = status.error_code() == grpc::StatusCode::UNAVAILABLE ||
                        status.error_code() == grpc::StatusCode::CANCELLED || status.ok();
    if (!broken || !connected_once) return status;
    if (progressed) {
      failures = 0;
      delay = retry.first_delay;
    }
    if (++failures > retry.attempts) {
      if (status.ok())
        return grpc::Status(grpc::StatusCode::UNAVAILABLE, "the watch stream of " + id +
                                                               " kept ending before the job did (" +
                                                               std::to_string(retry.attempts) + " reconnections)");
      return status;
    }
    if (callbacks.on_reconnect) callbacks.on_reconnect(status, failures);
    if (stop == nullptr)
      std::this_thread::sleep_for(delay);
    else if (!stop->wait(delay))
      return stopped;
    delay = std::min(delay * 2, retry.max_delay);
  }
}

grpc::Status Client::download_champion(const v1::DownloadChampionRequest& request, v1::ChampionHeader* header,
                                       const std::function<bool(std::string_view data)>& on_data) {
  grpc::ClientContext context;
  auto reader = stub_->DownloadChampion(&context, request);
  v1::ChampionChunk chunk;
  bool have_header = false;
  // ends the stream early with `status`, whatever the server would have said
  const auto abandon = [&](grpc::Status status) {
    context.TryCancel();
    (void)reader->Finish();
    return status;
  };
  while (reader->Read(&chunk)) {
    if (chunk.has_header()) {
      if (have_header) return abandon(grpc::Status(grpc::StatusCode::INTERNAL, "the server sent a second header"));
      *header = chunk.header();
      have_header = true;
    } else if (chunk.part_case() == v1::ChampionChunk::kData) {
      if (!have_header)
        return abandon(grpc::Status(grpc::StatusCode::INTERNAL, "the server sent data before the champion header"));
      if (!on_data(chunk.data()))
        return abandon(grpc::Status(grpc::StatusCode::CANCELLED, "download stopped by the receiver"));
    }
  }
  grpc::Status status = reader->Finish();
  if (status.ok() && !have_header)
    return grpc::Status(grpc::StatusCode::INTERNAL, "the champion stream ended without a header");
  return status;
}

// --- errors and exit codes ---

StatusClass classify(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return {kExitOk, ""};
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
      return {kExitUsage, "fix the value named above (`evoctl fields` lists every field with its default and limit)"};
    case grpc::StatusCode::NOT_FOUND:
      return {kExitNotFound, "`evoctl list --all` shows the jobs this server holds"};
    case grpc::StatusCode::FAILED_PRECONDITION:
      return {kExitFailedPrecondition, "`evoctl status JOB` shows the job's state"};
    case grpc::StatusCode::UNAVAILABLE:
      return {kExitUnavailable,
              "cannot reach evod at %s: is evod running? start it with `evod` or set --server / "
              "EVO_SERVER"};
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return {kExitUnavailable,
              "evod at %s did not answer in time: is evod running? start it with `evod` or set "
              "--server / EVO_SERVER"};
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return {kExitResourceExhausted,
              "the job can never fit this server: make it smaller (population, genome) or use a bigger server; "
              "`evoctl info` shows its memory"};
    case grpc::StatusCode::UNIMPLEMENTED:
      return {kExitError, "the server at %s does not have this call: `evoctl info` shows its version"};
    default:
      return {kExitError, ""};
  }
}

int exit_code(const grpc::Status& status) { return classify(status.error_code()).exit_code; }

int exit_code(const Status& status) {
  if (status.is_ok()) return kExitOk;
  return status.code() == StatusCode::kInvalidArgument ? kExitUsage : kExitError;
}

const char* status_code_name(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::UNKNOWN:
      return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED:
      return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

std::string error_text(const grpc::Status& status, const std::string& address, const std::string& hint) {
  std::string text = std::string("evoctl: ") + status_code_name(status.error_code()) + ": " + status.error_message();
  std::string h = hint.empty() ? classify(status.error_code()).hint : hint;
  if (const auto at = h.find("%s"); at != std::string::npos) h.replace(at, 2, address);
  if (!h.empty()) text += "\nevoctl: " + h;
  return text;
}

std::string error_text(const Status& status) { return "evoctl: " + status.message(); }

// --- job specs ---

Expected<v1::JobSpec> parse_job_json(std::string_view json) {
  // a byte order mark, which some editors write at the start of UTF-8 files
  if (json.starts_with(kUtf8ByteOrderMark)) json.remove_prefix(kUtf8ByteOrderMark.size());
  if (const auto key = duplicate_key(json)) {
    return invalid_argument("key " + evo::quoted(*key) + " is given twice: each field at most once");
  }
  v1::JobSpec spec;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto s = google::protobuf::util::JsonStringToMessage(std::string(json), &spec, options);
  if (!s.ok()) return invalid_argument("not a JobSpec in protobuf's JSON mapping: " + std::string(s.message()));
  return spec;
}

Expected<v1::JobSpec> load_job_file(const std::string& path) {
  auto text = read_text(path, "job file", kMaxJobFileBytes);
  if (!text) return text.status();
  auto spec = parse_job_json(*text);
  if (!spec) return invalid_argument("job file " + path + ": " + spec.status().message());
  if (is_robot_path(spec->walk().robot())) {
    const std::string robot = spec->walk().robot();
    const Status s = evo::set_robot(robot, std::filesystem::path(path).parent_path(), spec->mutable_walk());
    if (!s.is_ok()) return Status(s.code(), "job file " + path + ": walk.robot: " + s.message());
  }
  return spec;
}

Expected<v1::JobSpec> preset(std::string_view name) {
  const auto job = preset_job_file(name);
  if (!job) {
    std::string known;
    for (const auto& n : preset_names()) known += (known.empty() ? "" : ", ") + n;
    return invalid_argument("unknown preset \"" + std::string(name) + "\"; the presets are: " + known);
  }
  auto spec = parse_job_json(*job);
  if (!spec) return internal_error("preset " + std::string(name) + ": " + spec.status().message());
  return spec;
}

Expected<v1::JobSpec> build_job_spec(const std::string& job_file, const std::string& preset_name,
                                     const SpecFlags& flags) {
  if (!job_file.empty() && !preset_name.empty())
    return invalid_argument("give a job file or --preset, not both (flags override either)");
  v1::JobSpec spec;
  std::string origin;
  if (!job_file.empty()) {
    auto loaded = load_job_file(job_file);
    if (!loaded) return loaded.status();
    spec = std::move(*loaded);
    origin = "job file " + job_file;
  } else if (!preset_name.empty()) {
    auto named = preset(preset_name);
    if (!named) return named.status();
    spec = std::move(*named);
    origin = "the preset " + preset_name;
  }
  EVO_RETURN_IF_ERROR(flags.apply(spec, origin));
  return spec;
}

// --- job states ---

Expected<v1::JobState> parse_state(std::string_view text) {
  std::string name = upper(text);
  if (name.rfind("JOB_STATE_", 0) != 0) name = "JOB_STATE_" + name;
  v1::JobState state;
  if (!v1::JobState_Parse(name, &state) || state == v1::JOB_STATE_UNSPECIFIED)
    return invalid_argument("unknown job state \"" + std::string(text) +
                            "\"; the states are: queued, running, paused, succeeded, failed, cancelled");
  return state;
}

// --- JSON output ---

std::string to_json(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string json;
  const auto s = google::protobuf::util::MessageToJsonString(message, &json, options);
  if (!s.ok()) return "{\"error\": \"cannot print " + message.GetTypeName() + " as JSON\"}";
  return json;
}

// --- champion files ---

Status verify_champion(const v1::ChampionHeader& header, std::string_view bytes) {
  if (bytes.size() != header.total_bytes())
    return internal_error("received " + std::to_string(bytes.size()) + " bytes but the server announced " +
                          std::to_string(header.total_bytes()));
  if (const std::string sha = sha256_hex(bytes); sha != header.sha256())
    return internal_error("the SHA-256 of the received bytes is " + sha + " but the server announced " +
                          header.sha256());
  return Status::ok();
}

grpc::Status save_champion(Client& client, const v1::DownloadChampionRequest& request, const std::string& path,
                           v1::ChampionHeader* header, Status* local) {
  *local = Status::ok();
  std::string bytes;
  const grpc::Status s = client.download_champion(request, header, [&](std::string_view data) {
    // more than announced can only be wrong: stop before holding all of it
    if (bytes.size() + data.size() > header->total_bytes()) {
      *local = internal_error("the server sent more than the " + std::to_string(header->total_bytes()) +
                              " bytes it announced; " + path + " not written (download again)");
      return false;
    }
    bytes.append(data);
    return true;
  });
  if (!local->is_ok() || !s.ok()) return s;
  if (Status v = verify_champion(*header, bytes); !v.is_ok()) {
    *local = Status(v.code(), v.message() + "; " + path + " not written (download again)");
    return s;
  }
  *local = write_file_atomically(path, bytes);
  return s;
}

}  // namespace evo::client
