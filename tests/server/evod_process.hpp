// A real evod for tests: started on an ephemeral loopback port with its own state directory,
// its log in STATE_DIR.log, stopped by a signal or killed outright.
#pragma once

#include <arpa/inet.h>
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "evo/v1/evo.grpc.pb.h"
#include "temp_dir.hpp"

namespace evo::testing {

// The evod binary: $EVOD_PATH when set (a packed copy on another machine), else the one built here.
inline std::string evod_path() {
  const char* env = std::getenv("EVOD_PATH");
  return env != nullptr ? env : EVOD_PATH;
}

class EvodProcess {
 public:
  // `listen`: the address to serve on; port 0 picks a free one
  EvodProcess(std::string state_dir, std::vector<std::string> flags, std::string listen = "127.0.0.1:0")
      : state_dir_(std::move(state_dir)), flags_(std::move(flags)), listen_(std::move(listen)) {}
  ~EvodProcess() {
    if (pid_ > 0) kill_now();
  }

  // Starts evod and waits for its "evod: listening on ADDRESS" line.
  ::testing::AssertionResult start() {
    int out[2];
    if (pipe(out) != 0) return ::testing::AssertionFailure() << "pipe failed";
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], STDOUT_FILENO);
      const int log = ::open((state_dir_ + ".log").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      dup2(log, STDERR_FILENO);
      close(out[0]);
      std::vector<std::string> args = {evod_path(), "--listen", listen_, "--state-dir", state_dir_};
      args.insert(args.end(), flags_.begin(), flags_.end());
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(args[0].c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    std::string text;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (text.find('\n') == std::string::npos && std::chrono::steady_clock::now() < deadline) {
      pollfd p{out[0], POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) continue;
      char buf[256];
      const ssize_t n = read(out[0], buf, sizeof buf);
      if (n <= 0) break;
      text.append(buf, static_cast<std::size_t>(n));
    }
    close(out[0]);
    const std::string prefix = "evod: listening on ";
    if (text.rfind(prefix, 0) != 0) {
      return ::testing::AssertionFailure()
             << "evod did not start; it printed \"" << text << "\"; log: " << state_dir_ << ".log";
    }
    address_ = text.substr(prefix.size(), text.find('\n') - prefix.size());
    channel_ = grpc::CreateChannel(address_, grpc::InsecureChannelCredentials());
    stub_ = v1::Evo::NewStub(channel_);
    return ::testing::AssertionSuccess();
  }

  // Sends `signal` and returns the exit status (-1: killed by a signal).
  int stop(int signal = SIGTERM) {
    ::kill(pid_, signal);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  // kill -9: no checkpoint, no goodbye.
  void kill_now() { stop(SIGKILL); }

  const std::string& address() const { return address_; }
  v1::Evo::Stub& stub() { return *stub_; }

 private:
  std::string state_dir_;
  std::vector<std::string> flags_;
  std::string listen_;
  pid_t pid_ = -1;
  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Evo::Stub> stub_;
};

// A loopback port that was free a moment ago (for a server that must come back on the same one).
inline int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  const bool ok = bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n) == 0;
  close(fd);
  return ok ? ntohs(a.sin_port) : 0;
}

// A client context that gives up after `seconds`.
inline std::unique_ptr<grpc::ClientContext> context_for(int seconds) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  return c;
}

}  // namespace evo::testing
