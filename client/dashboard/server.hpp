// The dashboard's web server: the page (client/dashboard/web, built into one HTML file) and a small JSON and
// event-stream API over evod's gRPC API, on a loopback address. Every request becomes at most one call of
// evod; live updates come from the shared feeds (dashboard/feeds.hpp), so that a tab more costs evod nothing.
//
//   GET  /                              the page
//   GET  /api/info                      ServerInfo, and the evod address
//   GET  /api/presets                   [{"name", "job"}]: the presets' job files
//   GET  /api/jobs                      ListJobsResponse, every page
//   GET  /api/jobs/events               event stream: "jobs" (the list, when it changes), "failure"
//   POST /api/jobs                      submit: {"preset": NAME} or {"job": JOB FILE}; answers the Job
//   GET  /api/jobs/ID                   Job
//   GET  /api/jobs/ID/events            event stream: "job", "report", then "end" or "failure" (JobFeed)
//   GET  /api/jobs/ID/history           GetHistoryResponse, every report
//   POST /api/jobs/ID/pause|resume|cancel   answers the Job
//   GET  /api/jobs/ID/champion          the champion file, checked against its SHA-256
//   GET  /api/jobs/ID/replay            the champion replayed here: the 3D view's scene (evo::replay_scene_json)
//
// A failed call answers {"code", "message"} with the HTTP status of its gRPC code (400, 404, 409, 503, ...).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "dashboard/feeds.hpp"
#include "evo/status.hpp"
#include "evo_client.hpp"

namespace httplib {
class Server;
}

namespace evo::dashboard {

// Where the dashboard listens unless told otherwise: loopback only.
inline constexpr char kDefaultListen[] = "127.0.0.1:8080";

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port (port() tells which)
  // Requests served at once, event streams included (each open stream holds one).
  int max_connections = 256;
  // An event stream with nothing to say sends a comment this often, so that a closed tab is noticed.
  std::chrono::milliseconds heartbeat{15000};
  FeedOptions feeds;
};

class Server {
 public:
  // `connect` opens a client of evod (called once for requests, and once per feed).
  Server(std::function<client::Client()> connect, ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds the address; fails with a message naming it when it cannot.
  Status bind();
  // The port bound (after bind()).
  int port() const { return port_; }
  // Serves until stop() (from another thread or a signal handler's thread).
  void serve();
  // Ends serve(): event streams close, requests in flight finish.
  void stop();

  JobFeeds& feeds() { return feeds_; }

 private:
  void add_routes();

  ServerOptions options_;
  std::unique_ptr<httplib::Server> http_;
  client::Client client_;
  JobFeeds feeds_;
  std::atomic<bool> stopping_{false};
  int port_ = 0;
  struct ReplayCache;
  std::unique_ptr<ReplayCache> replays_;
};

// Options with host and port from "host:port" (the --listen flag); an error names the flag, the value and
// what it must be.
Expected<ServerOptions> parse_listen(const std::string& text);

// `evoctl dashboard`: serves until SIGINT or SIGTERM, saying where; returns evoctl's exit code.
int run_dashboard(std::function<client::Client()> connect, ServerOptions options, const std::string& evod_address);

}  // namespace evo::dashboard
