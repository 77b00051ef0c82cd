// dashboard_load: what open dashboard pages cost. Starts evod and `evoctl dashboard`, runs one walk job, and
// measures over a window with no page open and then with N event streams of that job open at once (each a
// browser tab's): evod's CPU use, the dashboard's resident memory and CPU use, and the events every stream got.
// The dashboard keeps one WatchJob stream per job, so evod should not see the N streams at all.
//
//   dashboard_load --clients 200 --seconds 20 --json load.json
#include <fcntl.h>
#include <httplib.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

extern char** environ;

#include "evo/command_line.hpp"

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// A child process whose first line of output matched a pattern.
struct Child {
  pid_t pid = -1;
  std::string match;
};

Child start(const std::vector<std::string>& args, const std::string& pattern) {
  int out[2];
  if (pipe(out) != 0) throw std::runtime_error("pipe failed");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addclose(&actions, out[0]);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  Child child;
  if (posix_spawn(&child.pid, argv[0], &actions, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot start " + args[0]);
  posix_spawn_file_actions_destroy(&actions);
  close(out[1]);
  std::string text;
  std::smatch m;
  const std::regex re(pattern);
  char buf[512];
  while (!std::regex_search(text, m, re)) {
    const ssize_t n = read(out[0], buf, sizeof buf);
    if (n <= 0) throw std::runtime_error(args[0] + " did not print " + pattern + "; it printed: " + text);
    text.append(buf, static_cast<std::size_t>(n));
  }
  child.match = m[1];
  close(out[0]);
  return child;
}

void stop(const Child& c) {
  kill(c.pid, SIGTERM);
  waitpid(c.pid, nullptr, 0);
}

// CPU seconds a process has used (user + system).
double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream fields(text.substr(text.rfind(')') + 2));
  std::string f;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && fields >> f; ++i) {
    if (i == 14) utime = std::stod(f);
    if (i == 15) stime = std::stod(f);
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// A process's resident memory now and at its peak, MiB.
std::pair<double, double> rss_mib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  double now = 0, peak = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) now = std::stod(line.substr(6)) / 1024.0;
    if (line.rfind("VmHWM:", 0) == 0) peak = std::stod(line.substr(6)) / 1024.0;
  }
  return {now, peak};
}

// What one window measured.
json window(pid_t evod, pid_t dashboard, double seconds, const std::function<json()>& during = {}) {
  const double evod0 = cpu_seconds(evod), dash0 = cpu_seconds(dashboard);
  const auto t0 = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto [rss, peak] = rss_mib(dashboard);
  json j = {{"seconds", wall},
            {"evod_cpu_percent", 100.0 * (cpu_seconds(evod) - evod0) / wall},
            {"dashboard_cpu_percent", 100.0 * (cpu_seconds(dashboard) - dash0) / wall},
            {"dashboard_rss_mib", rss},
            {"dashboard_peak_rss_mib", peak}};
  if (during) j.update(during());
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dashboard_load: evod's CPU and the dashboard's memory with and without N open event streams"};
  std::string evod_path = EVOD_PATH, evoctl_path = EVOCTL_PATH, json_path;
  int clients = 200;
  double seconds = 20;
  app.add_option("--evod", evod_path, "evod binary")->capture_default_str();
  app.add_option("--evoctl", evoctl_path, "evoctl binary")->capture_default_str();
  app.add_option("--clients", clients, "event streams open at once")->capture_default_str()->check(CLI::Range(1, 4000));
  app.add_option("--seconds", seconds, "length of each window")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--json", json_path, "write the results here");
  if (const auto rc = evo::parse_command_line(app, argc, argv)) return *rc;

  char state[] = "/tmp/dashboard_load_XXXXXX";
  if (mkdtemp(state) == nullptr) return 1;
  const Child evod = start({evod_path, "--listen", "127.0.0.1:0", "--state-dir", std::string(state) + "/state",
                            "--worker-threads", "1"},
                           "listening on (\\S+)");
  const Child dash = start({evoctl_path, "dashboard", "--server", evod.match, "--listen", "127.0.0.1:0",
                            "--max-connections", std::to_string(clients + 16)},
                           "http://127\\.0\\.0\\.1:(\\d+)/");
  const int port = std::stoi(dash.match);
  httplib::Client http("127.0.0.1", port);
  // a walk job of about 10 generations a second on one thread, for longer than the run
  const json spec = {{"name", "dashboard load"}, {"task", "walk"}, {"backend", "cpu"}, {"threads", 1},
                     {"walk", {{"robot", "quadruped"}, {"hidden", 8}, {"seconds", 2}}},
                     {"es", {{"strategy", "openai-es"}, {"population", 16}}},
                     {"budget", {{"generations", 1000000}}}};
  auto r = http.Post("/api/jobs", json{{"job", spec}}.dump(), "application/json");
  if (!r || r->status != 200) {
    std::fprintf(stderr, "dashboard_load: submit failed: %s\n", r ? r->body.c_str() : "no answer");
    return 1;
  }
  const std::string id = json::parse(r->body)["id"];
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the job runs

  fmt::print("dashboard_load: job {}, windows of {} s, then {} event streams\n", id, seconds, clients);
  const json idle = window(evod.pid, dash.pid, seconds);
  fmt::print("no page:     evod {:.1f}% CPU, dashboard {:.1f}% CPU, {:.1f} MiB\n", idle["evod_cpu_percent"].get<double>(),
             idle["dashboard_cpu_percent"].get<double>(), idle["dashboard_rss_mib"].get<double>());

  std::atomic<bool> done{false};
  std::vector<std::atomic<std::int64_t>> events(static_cast<std::size_t>(clients));
  std::vector<std::thread> streams;
  const std::string path = "/api/jobs/" + id + "/events";
  for (int c = 0; c < clients; ++c) {
    streams.emplace_back([&, c] {
      httplib::Client client("127.0.0.1", port);
      client.set_read_timeout(3600, 0);
      char previous = 0;  // an event ends with a blank line, which a chunk boundary may split
      client.Get(path.c_str(), [&](const char* data, std::size_t n) {
        for (std::size_t i = 0; i < n; ++i) {
          if (data[i] == '\n' && previous == '\n') ++events[static_cast<std::size_t>(c)];
          previous = data[i];
        }
        return !done;
      });
    });
  }
  std::this_thread::sleep_for(std::chrono::seconds(2));  // every stream has its history
  std::vector<std::int64_t> before(events.size());
  for (std::size_t c = 0; c < events.size(); ++c) before[c] = events[c];
  const json loaded = window(evod.pid, dash.pid, seconds, [&] {
    std::int64_t least = INT64_MAX, most = 0;
    for (std::size_t c = 0; c < events.size(); ++c) {
      least = std::min<std::int64_t>(least, events[c] - before[c]);
      most = std::max<std::int64_t>(most, events[c] - before[c]);
    }
    return json{{"clients", clients}, {"events_per_client_min", least}, {"events_per_client_max", most}};
  });
  fmt::print("{} streams: evod {:.1f}% CPU, dashboard {:.1f}% CPU, {:.1f} MiB (peak {:.1f}); each stream got {} to {} "
             "events in the window\n",
             clients, loaded["evod_cpu_percent"].get<double>(), loaded["dashboard_cpu_percent"].get<double>(),
             loaded["dashboard_rss_mib"].get<double>(), loaded["dashboard_peak_rss_mib"].get<double>(),
             loaded["events_per_client_min"].get<std::int64_t>(), loaded["events_per_client_max"].get<std::int64_t>());
  // with the job paused, every stream catches up: each must then have had every event of the job's feed
  http.Post(("/api/jobs/" + id + "/pause").c_str());
  std::this_thread::sleep_for(std::chrono::seconds(5));
  std::int64_t least = INT64_MAX, most = 0;
  for (const auto& e : events) {
    least = std::min<std::int64_t>(least, e);
    most = std::max<std::int64_t>(most, e);
  }
  const json caught_up = {{"events_per_client_min", least}, {"events_per_client_max", most}};
  fmt::print("paused, 5 s later: each stream had {} to {} events in all{}\n", least, most,
             least == most ? ", every stream every event" : "");
  done = true;
  stop(dash);  // ends the streams
  for (auto& t : streams) t.join();
  stop(evod);
  std::filesystem::remove_all(state);
  if (!json_path.empty()) std::ofstream(json_path) << json{{"job", id}, {"idle", idle}, {"loaded", loaded}, {"caught_up", caught_up}}.dump(2)
                              << "\n";
  return least == most ? 0 : 1;
}
