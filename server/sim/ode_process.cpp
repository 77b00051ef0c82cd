// ODE in this process and its threads: initialisation, the message handlers, and ThreadPhysics.
#include "sim/world.hpp"

#include <ode/ode.h>

#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <string>

#include "sim/world_state.hpp"

namespace evo::sim {

namespace {

// the process-wide ODE state and the calling thread's
std::atomic<bool> g_ode_ready{false};
thread_local ThreadPhysics* t_physics = nullptr;
thread_local std::int64_t t_messages = 0;
thread_local char t_last_message[512] = "";

// ODE's warnings (dMessage) return normally: count them and keep the text for the caller
void on_ode_message(int errnum, const char* msg, va_list ap) {
  ++t_messages;
  const int n = std::snprintf(t_last_message, sizeof t_last_message, "ODE message %d: ", errnum);
  if (n > 0 && static_cast<std::size_t>(n) < sizeof t_last_message) {
    std::vsnprintf(t_last_message + n, sizeof t_last_message - static_cast<std::size_t>(n), msg, ap);
  }
}

// dError and dDebug are fatal in ODE (exit(1) and abort() follow the handler): say so on stderr.
// They cannot be made into a failed evaluation: the handler's only way past the abort() is to
// throw or longjmp out of the middle of an ODE call (dWorldStep, dBodySetMass), which skips the
// destructors of ODE's C++ frames (undefined behaviour for longjmp) and leaves the world, its
// step memory arena and the thread's ODE data half-updated, so nothing on this thread could use
// ODE again. What ODE asserts on is refused instead when a robot is read (parse_robot's limits,
// docs/ROBOTS.md).
void on_ode_error(int errnum, const char* msg, va_list ap) {
  std::fprintf(stderr, "evo::sim: fatal ODE error %d: ", errnum);
  std::vfprintf(stderr, msg, ap);
  std::fprintf(stderr, " (ODE exits the process now)\n");
  std::fflush(stderr);
}

void on_ode_debug(int errnum, const char* msg, va_list ap) {
  std::fprintf(stderr, "evo::sim: ODE internal assertion %d: ", errnum);
  std::vfprintf(stderr, msg, ap);
  std::fprintf(stderr, " (ODE aborts the process now)\n");
  std::fflush(stderr);
}

}  // namespace

Status no_thread_physics(const char* what) {
  return failed_precondition(std::string(what) +
                             ": this thread has no evo::sim::ThreadPhysics (construct one before any ODE call)");
}

Status init_ode_process() {
  static std::once_flag once;
  static Status result;
  std::call_once(once, [] {
    if (dInitODE2(0) == 0) {
      result = internal_error("dInitODE2 failed: ODE could not initialise");
      return;
    }
    if (dCheckConfiguration("ODE_double_precision") == 0) {
      result = internal_error(std::string("ODE is not built in double precision: ") + dGetConfiguration());
      return;
    }
    dSetMessageHandler(on_ode_message);
    dSetErrorHandler(on_ode_error);
    dSetDebugHandler(on_ode_debug);
    g_ode_ready.store(true, std::memory_order_release);
  });
  return result;
}

std::int64_t ode_message_count() { return t_messages; }

std::string last_ode_message() { return t_last_message; }

ThreadPhysics::ThreadPhysics() {
  if (!g_ode_ready.load(std::memory_order_acquire)) {
    status_ = failed_precondition("ThreadPhysics: call evo::sim::init_ode_process() first");
    return;
  }
  if (t_physics != nullptr) {
    status_ = failed_precondition("ThreadPhysics: this thread already has one");
    return;
  }
  if (dAllocateODEDataForThread(dAllocateMaskAll) == 0) {
    status_ = resource_exhausted("ThreadPhysics: dAllocateODEDataForThread failed");
    return;
  }
  auto threading = std::make_shared<detail::StepThreading>();
  threading->impl = dThreadingAllocateSelfThreadedImplementation();
  if (threading->impl == nullptr) {
    status_ = resource_exhausted("ThreadPhysics: dThreadingAllocateSelfThreadedImplementation failed");
    return;
  }
  threading->functions = dThreadingImplementationGetFunctions(threading->impl);
  threading_ = std::move(threading);
  t_physics = this;
  registered_ = true;
}

// with dInitODE2(0) ODE frees a thread's data itself: dCleanupODEAllDataForThread must not be called
ThreadPhysics::~ThreadPhysics() {
  if (registered_) t_physics = nullptr;
}

ThreadPhysics* ThreadPhysics::current() { return t_physics; }

Status use_ode_on_this_thread(std::optional<ThreadPhysics>& guard) {
  EVO_RETURN_IF_ERROR(init_ode_process());
  if (ThreadPhysics::current() != nullptr) return Status::ok();
  guard.emplace();
  return guard->status();
}

}  // namespace evo::sim
