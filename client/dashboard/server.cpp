#include "dashboard/server.hpp"

#include <httplib.h>

#include <pthread.h>

#include <charconv>
#include <csignal>
#include <cstdio>
#include <list>
#include <mutex>
#include <utility>

#include <nlohmann/json.hpp>

#include "dashboard/page.hpp"
#include "evo/champion.hpp"
#include "evo/grpc_status.hpp"
#include "sim/replay.hpp"

namespace evo::dashboard {
namespace {

using nlohmann::json;

// Replays kept, by the champion file's SHA-256: replaying a humanoid takes seconds.
constexpr std::size_t kReplaysKept = 8;
// How long an event stream's wait lasts before it looks whether the server is stopping.
constexpr std::chrono::milliseconds kStreamSlice{250};

int http_status(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return 200;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
      return 400;
    case grpc::StatusCode::NOT_FOUND:
      return 404;
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::FAILED_PRECONDITION:
      return 409;
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return 429;
    case grpc::StatusCode::UNAVAILABLE:
      return 503;
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return 504;
    default:
      return 500;
  }
}

void answer_error(httplib::Response& res, const grpc::Status& status) {
  res.status = http_status(status.error_code());
  res.set_content(
      json{{"code", client::status_code_name(status.error_code())}, {"message", status.error_message()}}.dump(),
      "application/json");
}

void answer_error(httplib::Response& res, const Status& status) { answer_error(res, to_grpc(status)); }

// Answers a call's message, or its error.
void answer(httplib::Response& res, const grpc::Status& status, const google::protobuf::Message& message) {
  if (!status.ok()) return answer_error(res, status);
  res.set_content(client::to_json(message), "application/json");
}

// The id after which a reconnecting browser wants events: its Last-Event-ID header, else -1 (all).
std::int64_t last_event_id(const httplib::Request& req) {
  const std::string text = req.get_header_value("Last-Event-ID");
  if (text.empty()) return -1;
  try {
    return std::stoll(text);
  } catch (const std::exception&) {
    return -1;
  }
}

}  // namespace

// The scenes of the latest replays, most recent first.
struct Server::ReplayCache {
  std::mutex mutex;
  std::list<std::pair<std::string, std::string>> scenes;  // sha256, scene

  std::optional<std::string> find(const std::string& sha256) {
    std::lock_guard lock(mutex);
    for (auto it = scenes.begin(); it != scenes.end(); ++it) {
      if (it->first != sha256) continue;
      scenes.splice(scenes.begin(), scenes, it);
      return scenes.front().second;
    }
    return std::nullopt;
  }
  void add(const std::string& sha256, std::string scene) {
    std::lock_guard lock(mutex);
    scenes.emplace_front(sha256, std::move(scene));
    if (scenes.size() > kReplaysKept) scenes.pop_back();
  }
};

Server::Server(std::function<client::Client()> connect, ServerOptions options)
    : options_(std::move(options)),
      http_(std::make_unique<httplib::Server>()),
      client_(connect()),
      feeds_(std::move(connect), options_.feeds),
      replays_(std::make_unique<ReplayCache>()) {
  const int connections = options_.max_connections;
  http_->new_task_queue = [connections] { return new httplib::ThreadPool(connections); };
  add_routes();
}

Server::~Server() { stop(); }

Status Server::bind() {
  if (options_.port == 0) {
    port_ = http_->bind_to_any_port(options_.host);
    if (port_ <= 0) return unavailable("cannot listen on " + options_.host + " (any port)");
  } else {
    if (!http_->bind_to_port(options_.host, options_.port))
      return unavailable("cannot listen on " + options_.host + ":" + std::to_string(options_.port) +
                         " (in use, or not an address of this machine)");
    port_ = options_.port;
  }
  return Status::ok();
}

void Server::serve() { http_->listen_after_bind(); }

void Server::stop() {
  stopping_ = true;
  http_->stop();
}

void Server::add_routes() {
  httplib::Server& http = *http_;

  // streams the events of `log` after the request's Last-Event-ID until it ends, the browser goes or the
  // server stops; `touch` runs at every wake (the job list's poll goes on while someone follows it)
  const auto stream = [this](const httplib::Request& req, httplib::Response& res, std::shared_ptr<const void> owner,
                             const EventLog& log, std::function<void()> touch) {
    res.set_header("Cache-Control", "no-cache");
    std::int64_t last = last_event_id(req);
    auto quiet_since = std::chrono::steady_clock::now();
    res.set_chunked_content_provider("text/event-stream", [this, owner, &log, touch, last, quiet_since](
                                                              std::size_t, httplib::DataSink& sink) mutable {
      if (stopping_) return false;
      if (touch) touch();
      std::vector<Event> events;
      switch (log.wait_after(last, kStreamSlice, &events)) {
        case EventLog::Wait::kEvents:
          for (const Event& e : events) {
            const std::string text = sse_text(e);
            if (!sink.write(text.data(), text.size())) return false;
            last = e.id;
          }
          quiet_since = std::chrono::steady_clock::now();
          return true;
        case EventLog::Wait::kTimeout:
          if (std::chrono::steady_clock::now() - quiet_since < options_.heartbeat) return true;
          quiet_since = std::chrono::steady_clock::now();
          return sink.write(": keep-alive\n\n", 14);
        case EventLog::Wait::kEnded:
          sink.done();
          return true;
      }
      return false;
    });
  };

  http.Get("/", [](const httplib::Request&, httplib::Response& res) {
    if (!page_built()) {
      res.status = 503;
      res.set_content(std::string("evo-dash: ") + kPageMissing + "\n", "text/plain");
      return;
    }
    res.set_content(std::string(page_html()), "text/html; charset=utf-8");
  });

  http.Get("/api/info", [this](const httplib::Request&, httplib::Response& res) {
    v1::ServerInfo info;
    const grpc::Status s = client_.get_server_info(&info);
    if (!s.ok()) return answer_error(res, s);
    json j = json::parse(client::to_json(info));
    j["address"] = client_.address();
    res.set_content(j.dump(), "application/json");
  });

  http.Get("/api/presets", [](const httplib::Request&, httplib::Response& res) {
    json presets = json::array();
    for (const std::string& name : client::preset_names())
      presets.push_back({{"name", name}, {"job", json::parse(*client::preset_job_file(name))}});
    res.set_content(presets.dump(), "application/json");
  });

  http.Get("/api/jobs", [this](const httplib::Request&, httplib::Response& res) {
    v1::ListJobsResponse response;
    answer(res, client_.list_jobs(v1::ListJobsRequest(), true, &response), response);
  });

  http.Get("/api/jobs/events", [this, stream](const httplib::Request& req, httplib::Response& res) {
    stream(req, res, nullptr, feeds_.jobs(), [this] { feeds_.jobs(); });
  });

  http.Post("/api/jobs", [this](const httplib::Request& req, httplib::Response& res) {
    const json body = json::parse(req.body, nullptr, false);
    if (body.is_discarded() || !body.is_object())
      return answer_error(
          res, invalid_argument("request body: expected a JSON object {\"preset\": NAME} or {\"job\": JOB FILE}"));
    Expected<v1::JobSpec> spec = invalid_argument("request body: give \"preset\" (a name) or \"job\" (a job file)");
    if (body.contains("preset") && body.contains("job"))
      spec = invalid_argument("request body: give \"preset\" or \"job\", not both");
    else if (body.contains("preset") && body["preset"].is_string())
      spec = client::preset(body["preset"].get<std::string>());
    else if (body.contains("job") && body["job"].is_object())
      spec = client::parse_job_json(body["job"].dump());
    if (!spec) return answer_error(res, spec.status());
    v1::Job job;
    answer(res, client_.submit_job(*spec, &job), job);
  });

  http.Get(R"(/api/jobs/([^/]+))", [this](const httplib::Request& req, httplib::Response& res) {
    v1::Job job;
    answer(res, client_.get_job(req.matches[1], &job), job);
  });

  http.Get(R"(/api/jobs/([^/]+)/events)", [this, stream](const httplib::Request& req, httplib::Response& res) {
    std::shared_ptr<const JobFeed> feed = feeds_.job(req.matches[1]);
    const EventLog& log = feed->log();
    stream(req, res, std::move(feed), log, nullptr);
  });

  http.Get(R"(/api/jobs/([^/]+)/history)", [this](const httplib::Request& req, httplib::Response& res) {
    v1::GetHistoryResponse history;
    answer(res, client_.get_history(req.matches[1], 0, &history), history);
  });

  const auto job_action = [this](grpc::Status (client::Client::*call)(const std::string&, v1::Job*)) {
    return [this, call](const httplib::Request& req, httplib::Response& res) {
      v1::Job job;
      answer(res, (client_.*call)(req.matches[1], &job), job);
    };
  };
  http.Post(R"(/api/jobs/([^/]+)/pause)", job_action(&client::Client::pause_job));
  http.Post(R"(/api/jobs/([^/]+)/resume)", job_action(&client::Client::resume_job));
  http.Post(R"(/api/jobs/([^/]+)/cancel)", job_action(&client::Client::cancel_job));

  // the champion's bytes, checked; an error is answered and nullopt returned
  const auto champion_bytes = [this](const std::string& id, httplib::Response& res,
                                     v1::ChampionHeader* header) -> std::optional<std::string> {
    v1::DownloadChampionRequest request;
    request.set_id(id);
    std::string bytes;
    const grpc::Status s = client_.download_champion(request, header, [&](std::string_view data) {
      bytes.append(data);
      return true;
    });
    if (!s.ok()) {
      answer_error(res, s);
      return std::nullopt;
    }
    if (Status v = client::verify_champion(*header, bytes); !v.is_ok()) {
      answer_error(res, grpc::Status(grpc::StatusCode::DATA_LOSS, v.message()));
      return std::nullopt;
    }
    return bytes;
  };

  http.Get(R"(/api/jobs/([^/]+)/champion)", [champion_bytes](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    v1::ChampionHeader header;
    auto bytes = champion_bytes(id, res, &header);
    if (!bytes) return;
    res.set_header("Content-Disposition", "attachment; filename=\"" + id + ".champion.json\"");
    res.set_content(std::move(*bytes), "application/json");
  });

  http.Get(R"(/api/jobs/([^/]+)/replay)", [this, champion_bytes](const httplib::Request& req, httplib::Response& res) {
    const std::string id = req.matches[1];
    v1::ChampionHeader header;
    auto bytes = champion_bytes(id, res, &header);
    if (!bytes) return;
    if (auto scene = replays_->find(header.sha256())) return res.set_content(std::move(*scene), "application/json");
    auto champion = parse_champion(*bytes, id + " champion");
    if (!champion) return answer_error(res, champion.status());
    auto replay = replay_champion(*champion);
    if (!replay) return answer_error(res, replay.status());
    std::string scene = replay_scene_json(*champion, *replay);
    replays_->add(header.sha256(), scene);
    res.set_content(std::move(scene), "application/json");
  });
}

Expected<ServerOptions> parse_listen(const std::string& text) {
  ServerOptions options;
  const std::size_t colon = text.rfind(':');
  const std::string what = "--listen = \"" + text + "\": ";
  if (colon == std::string::npos || colon == 0) return invalid_argument(what + "expected host:port");
  options.host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  int value = -1;
  const auto [end, error] = std::from_chars(port.data(), port.data() + port.size(), value);
  if (port.empty() || error != std::errc() || end != port.data() + port.size() || value < 0 || value > 65535)
    return invalid_argument(what + "the port must be a number in [0, 65535]");
  options.port = value;
  return options;
}

int run_dashboard(std::function<client::Client()> connect, ServerOptions options, const std::string& evod_address) {
  // SIGINT and SIGTERM go to one thread that stops the server; every thread started from here blocks them
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  Server server(std::move(connect), options);
  if (Status s = server.bind(); !s.is_ok()) {
    std::fprintf(stderr, "evoctl: %s\n", s.message().c_str());
    return client::kExitUnavailable;
  }
  std::printf("dashboard: http://%s:%d/ (evod at %s); Ctrl-C stops it\n", options.host.c_str(), server.port(),
              evod_address.c_str());
  if (!page_built()) std::printf("dashboard: %s; the API still answers\n", kPageMissing);
  std::fflush(stdout);
  std::thread stopper([&] {
    int signal = 0;
    sigwait(&signals, &signal);
    server.stop();
  });
  server.serve();
  pthread_kill(stopper.native_handle(), SIGTERM);  // ends the wait when serve() ended on its own
  stopper.join();
  return client::kExitOk;
}

}  // namespace evo::dashboard
