// Physics workers in lockstep with a shard controller: per shard and control step, a barrier where
// the coordinator (evaluate's thread) launches the shard's controllers.
#include "sim/lockstep_pool.hpp"

#include <new>
#include <span>
#include <string>
#include <utility>

namespace evo::sim {

LockstepPool::LockstepPool(const RobotModel& model, const PhysicsParams& params) : model_(model), params_(params) {}

Expected<std::unique_ptr<LockstepPool>> LockstepPool::create(const RobotModel& model, const PhysicsParams& params,
                                                             int threads) {
  EVO_RETURN_IF_ERROR(prepare_workers(params, threads));
  std::unique_ptr<LockstepPool> pool(new LockstepPool(model, params));
  pool->workers_.reserve(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) pool->workers_.emplace_back([p = pool.get(), t] { p->worker_main(t); });
  std::unique_lock lock(pool->mutex_);
  pool->arrived_.wait(lock, [&] { return pool->started_ == threads; });
  Status error = pool->start_error_;
  lock.unlock();
  if (!error.is_ok()) return error;
  return pool;
}

LockstepPool::~LockstepPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void LockstepPool::worker_main(int index) {
  ThreadPhysics physics;
  {
    std::lock_guard lock(mutex_);
    ++started_;
    if (!physics.status().is_ok() && start_error_.is_ok()) {
      start_error_ = Status(physics.status().code(), "worker " + std::to_string(index) + ": " + physics.status().message());
    }
  }
  arrived_.notify_all();

  std::int64_t seen = 0;
  for (;;) {
    std::unique_lock lock(mutex_);
    wake_.wait(lock, [&] { return stop_ || evaluation_ != seen; });
    if (stop_) break;
    seen = evaluation_;
    lock.unlock();
    run_worker(index);
    lock.lock();
    ++finished_;
    lock.unlock();
    arrived_.notify_all();
  }
  // the worlds this worker may have built (any thread with ODE data may destroy a world)
  const auto threads = static_cast<std::size_t>(workers_.size());
  for (std::size_t r = static_cast<std::size_t>(index); r < worlds_.size(); r += threads) worlds_[r].reset();
}

void LockstepPool::record_error(int robot, const Status& error) {
  std::lock_guard lock(mutex_);
  // the lowest robot's error, so that it does not depend on the thread or shard count
  if (error_robot_ < 0 || robot < error_robot_) {
    error_robot_ = robot;
    error_ = error;
  }
}

void LockstepPool::run_worker(int index) {
  const int threads = static_cast<int>(workers_.size());
  const auto inputs = static_cast<std::size_t>(inputs_);
  const auto outputs = static_cast<std::size_t>(outputs_);
  // robot r's control step k: the episode's start (k = 0), or the last actions applied and
  // control_every physics steps; both leave the next inputs in its sensors row
  const auto step_robot = [&](int r, int k) -> Status {
    std::optional<RobotWorld>& world = worlds_[static_cast<std::size_t>(r)];
    Episode& episode = episodes_[static_cast<std::size_t>(r)];
    const std::span<float> sensors(sensors_ + r * inputs, inputs);
    if (k == 0) {
      if (!world) {
        auto built = RobotWorld::create(model_, params_);
        if (!built) return built.status();
        world.emplace(std::move(*built));
      }
      return episode.begin(*world, walk_, destinations_ ? &destinations_[r % trials_] : nullptr, sensors);
    }
    if (!episode.running() || failed_[static_cast<std::size_t>(r)]) return Status::ok();
    return episode.advance(*world, std::span<const float>(actions_ + r * outputs, outputs), sensors);
  };

  for (int k = 0;; ++k) {
    bool any = false;
    for (Shard& shard : shards_) {
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return shard.go >= k || stop_; });
        if (shard.go == kShardOver || stop_) continue;
      }
      any = true;
      int running = 0;
      for (int i = index; i < shard.count; i += threads) {
        const int r = shard.first + i;
        // a failed robot stops running; the others go on, so that the lowest failing one is
        // found whatever the timing
        try {
          const Status s = step_robot(r, k);
          if (!s.is_ok()) {
            failed_[static_cast<std::size_t>(r)] = 1;
            record_error(r, s);
          } else if (!failed_[static_cast<std::size_t>(r)] && episodes_[static_cast<std::size_t>(r)].running()) {
            ++running;
          }
        } catch (const std::bad_alloc&) {
          failed_[static_cast<std::size_t>(r)] = 1;
          record_error(r, resource_exhausted("out of memory"));
        } catch (...) {
          failed_[static_cast<std::size_t>(r)] = 1;
          record_error(r, internal_error("unexpected exception"));
        }
      }
      std::lock_guard lock(mutex_);
      shard.running += running;
      if (++shard.arrived == threads) arrived_.notify_all();
    }
    if (!any) return;
  }
}

Status LockstepPool::coordinate(control::ShardController& controller) {
  const int threads = static_cast<int>(workers_.size());
  const auto end_all = [&] {
    for (Shard& shard : shards_) shard.go = kShardOver;
    wake_.notify_all();
  };
  for (int k = 0;; ++k) {
    bool any = false;
    for (int s = 0; s < static_cast<int>(shards_.size()); ++s) {
      Shard& shard = shards_[static_cast<std::size_t>(s)];
      {
        std::unique_lock lock(mutex_);
        if (shard.go == kShardOver) continue;
        arrived_.wait(lock, [&] { return shard.arrived == threads; });
        const int running = shard.running;
        shard.arrived = 0;
        shard.running = 0;
        if (running == 0) {
          shard.go = kShardOver;
          wake_.notify_all();
          continue;
        }
      }
      any = true;
      // the workers step the other shards meanwhile
      Status launched = controller.launch(s, shard.first, shard.count, k == 0);
      // (after a failed launch the wait drains what it queued)
      const Status waited = controller.wait(s);
      if (launched.is_ok()) launched = waited;
      std::lock_guard lock(mutex_);
      if (!launched.is_ok()) {
        end_all();
        return launched;
      }
      shard.go = k + 1;
      wake_.notify_all();
    }
    if (!any) return Status::ok();
  }
}

Status LockstepPool::evaluate(control::ShardController& controller, const tasks::GenomeBatch& genomes,
                              const WalkParams& walk, float* fitness, EpisodeStats* stats_out,
                              const std::vector<Destination>& destinations) {
  std::lock_guard serial(evaluate_mutex_);
  if (stats_out != nullptr) *stats_out = EpisodeStats{};
  const bool goal = !destinations.empty();
  EVO_RETURN_IF_ERROR(check_controller(model_, controller.shape(), goal));
  EVO_RETURN_IF_ERROR(validate(walk));
  if (genomes.count < 0) return invalid_argument("evaluate count = " + std::to_string(genomes.count) + " must be >= 0");
  if (genomes.count == 0) return Status::ok();
  if (fitness == nullptr) return invalid_argument("evaluate: fitness must not be null");
  const int trials = goal ? static_cast<int>(destinations.size()) : 1;
  EVO_RETURN_IF_ERROR(controller.begin(genomes, trials));
  const control::ControllerTimes times_before = controller.times();
  const int robots = genomes.count * trials;

  // the workers are idle: size the per-robot state and cut the shards
  if (worlds_.size() < static_cast<std::size_t>(robots)) {
    worlds_.resize(static_cast<std::size_t>(robots));
    episodes_.resize(static_cast<std::size_t>(robots));
  }
  failed_.assign(static_cast<std::size_t>(robots), 0);
  const int slots = controller.shards();
  std::unique_lock lock(mutex_);
  shards_.assign(static_cast<std::size_t>(slots), Shard{});
  for (int s = 0; s < slots; ++s) {
    Shard& shard = shards_[static_cast<std::size_t>(s)];
    shard.first = static_cast<int>(static_cast<std::int64_t>(robots) * s / slots);
    shard.count = static_cast<int>(static_cast<std::int64_t>(robots) * (s + 1) / slots) - shard.first;
    shard.go = shard.count > 0 ? 0 : kShardOver;
  }
  walk_ = walk;
  destinations_ = goal ? destinations.data() : nullptr;
  trials_ = trials;
  inputs_ = controller.shape().inputs;
  outputs_ = controller.shape().outputs;
  sensors_ = controller.sensors();
  actions_ = controller.actions();
  error_robot_ = -1;
  error_ = Status::ok();
  finished_ = 0;
  ++evaluation_;
  lock.unlock();
  wake_.notify_all();

  Status controlled;
  try {
    controlled = coordinate(controller);
  } catch (const std::bad_alloc&) {
    controlled = resource_exhausted("lockstep controller loop: out of memory");
  } catch (...) {
    controlled = internal_error("lockstep controller loop: unexpected exception");
  }
  lock.lock();
  if (!controlled.is_ok()) {
    for (Shard& shard : shards_) shard.go = kShardOver;
    wake_.notify_all();
  }
  arrived_.wait(lock, [&] { return finished_ == static_cast<int>(workers_.size()); });
  lock.unlock();
  EVO_RETURN_IF_ERROR(controlled);
  if (error_robot_ >= 0) {
    return Status(error_.code(), "genome " + std::to_string(error_robot_ / trials) + ": " + error_.message());
  }

  // the episodes' outcomes, in robot order
  EpisodeStats stats;
  const control::ControllerTimes times_after = controller.times();
  stats.controller_seconds = times_after.controller_seconds - times_before.controller_seconds;
  stats.transfer_seconds = times_after.transfer_seconds - times_before.transfer_seconds;
  robot_fitness_.resize(static_cast<std::size_t>(robots));
  for (int r = 0; r < robots; ++r) {
    const EpisodeResult result = episodes_[static_cast<std::size_t>(r)].result(*worlds_[static_cast<std::size_t>(r)]);
    robot_fitness_[static_cast<std::size_t>(r)] = result.fitness;
    ++stats.episodes;
    stats.falls += result.fell ? 1 : 0;
    stats.blow_ups += result.blew_up ? 1 : 0;
    stats.steps += result.steps;
  }
  for (int i = 0; i < genomes.count; ++i) {
    const float* trial_fitness = &robot_fitness_[static_cast<std::size_t>(i) * trials];
    fitness[i] = goal ? mean_over_trials(trial_fitness, trials) : trial_fitness[0];
  }
  if (stats_out != nullptr) *stats_out = stats;
  return Status::ok();
}

}  // namespace evo::sim
