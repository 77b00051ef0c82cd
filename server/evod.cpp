// evod: the evo server. Holds jobs in a state directory, runs them on the GPU (or the CPU), and
// serves the evo.v1 API over gRPC, with standard health checking and reflection.
//
//   evod                                   # 127.0.0.1:7433, state in ~/.local/state/evod
//   evod --listen 0.0.0.0:7433 --state-dir /var/lib/evod --max-running-jobs 4
//   evod --config /etc/evod.toml           # the same options as key = value lines
//
// SIGTERM or SIGINT: stop accepting jobs, checkpoint the running ones, exit 0.
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "es/engine.hpp"
#include "evo/champion.hpp"
#include "evo/command_line.hpp"
#include "jobs/job_manager.hpp"
#include "rpc/evo_service.hpp"

namespace {

std::string default_state_dir() {
  if (const char* dir = std::getenv("EVO_STATE_DIR")) return dir;
  if (const char* state = std::getenv("XDG_STATE_HOME")) return std::string(state) + "/evod";
  if (const char* home = std::getenv("HOME")) return std::string(home) + "/.local/state/evod";
  return "evod-state";
}

}  // namespace

int main(int argc, char** argv) {
  evo::jobs::ManagerConfig config;
  config.state_dir = default_state_dir();
  std::string listen = "127.0.0.1:7433";
  std::string log_level = "info";

  CLI::App app{"evod: the evo server (backends: " + evo::es::compiled_backends() + ")"};
  app.set_config("--config", "", "read these options from a TOML or INI file (key = value)");
  app.add_option("--listen", listen, "address to serve on; port 0 picks a free one")->capture_default_str();
  app.add_option("--state-dir", config.state_dir, "job records, history, checkpoints and champions")
      ->capture_default_str();
  app.add_option("--max-running-jobs", config.max_running_jobs, "jobs that run at once; the rest queue")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--worker-threads", config.worker_threads, "CPU threads per job (0: one per core)")
      ->check(CLI::Range(0, 1024))
      ->capture_default_str();
  app.add_option("--checkpoint-every", config.checkpoint_every, "generations between checkpoints and kept champions")
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  app.add_option("--checkpoint-seconds", config.checkpoint_seconds,
                 "and at least this much running time between them, s (0: every --checkpoint-every generations)")
      ->check(CLI::Range(0.0, 1e9))
      ->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
  app.set_version_flag("--version", std::string("evod ") + evo::evo_version());
  if (const auto rc = evo::parse_command_line(app, argc, argv)) return *rc;
  // the log goes to stderr; stdout carries only the "listening on" line, for scripts and tests
  spdlog::set_default_logger(spdlog::stderr_color_mt("evod"));
  spdlog::set_level(spdlog::level::from_str(log_level));

  // signals go to one thread that waits for them; block them before any other thread starts
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  auto manager = evo::jobs::JobManager::open(config);
  if (!manager) {
    std::fprintf(stderr, "evod: %s: %s\n", evo::status_code_name(manager.status().code()),
                 manager.status().message().c_str());
    return 1;
  }
  evo::rpc::EvoService service(**manager);
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
  builder.RegisterService(&service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    std::fprintf(stderr, "evod: cannot listen on %s (in use, or not an address of this machine)\n", listen.c_str());
    return 1;
  }
  const std::string address = listen.substr(0, listen.rfind(':')) + ":" + std::to_string(port);
  spdlog::info("evod {} listening on {}, state in {}, backends {}", evo::evo_version(), address, config.state_dir,
               evo::es::compiled_backends());
  std::printf("evod: listening on %s\n", address.c_str());
  std::fflush(stdout);

  std::thread stopper([&] {
    int signal = 0;
    sigwait(&signals, &signal);
    spdlog::info("evod: {} received: checkpointing running jobs", signal == SIGTERM ? "SIGTERM" : "SIGINT");
    (*manager)->shutdown();
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  });
  server->Wait();
  stopper.join();
  spdlog::info("evod: stopped");
  return 0;
}
