// A job as the user describes it (JobSpec), and as the engine runs it (JobModel).
//
// compile_job() is the one place where user input is checked: every later stage takes a
// JobModel and may assume its fields are in range (MuJoCo's spec -> model split).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "evo/analytic.hpp"
#include "evo/elman.hpp"
#include "evo/robot.hpp"
#include "evo/status.hpp"

namespace evo {

// How fitness becomes roulette-wheel weight.
enum class Shaping {
  kMinMax,  // (f - min) / (max - min): the paper's standardisation
  kRank,    // linear rank: best of n finite gets n, worst gets 1
};

// How the first population is drawn.
enum class InitDistribution {
  kUniform,  // uniform in [lower, upper]
  kNormal,   // N((lower + upper) / 2, init_sigma^2), clamped to the bounds
};

// Where the population lives and the operators run.
enum class Backend {
  kAuto,  // CUDA when a device is present, else CPU
  kCpu,
  kCuda,
};

// Evolution-strategy hyperparameters, with the paper's defaults.
struct EsParams {
  int population = 100;         // mu: parents kept each generation
  int offspring = 0;            // lambda: children bred each generation; 0 means mu
  float crossover_rate = 0.7f;  // probability that a pair is recombined rather than copied
  float mutation_rate = 0.01f;  // probability that one gene is perturbed
  float mutation_sigma = 0.1f;  // standard deviation of a gene's perturbation, in gene units
  float elite_fraction = 0.2f;  // floor(elite_fraction * mu) best of parents + offspring survive
  Shaping shaping = Shaping::kMinMax;
};

// Where the controllers of a robot task run; results are the same bits either way.
enum class Placement {
  kAuto,  // the CPU on the CPU backend; on CUDA, the GPU where the Elman step would cost the workers
          // a measured share of their physics time (docs/PHYSICS.md, "Placement")
  kCpu,   // inside the physics workers, one Elman step per robot per control step
  kGpu,   // batched on the device for all robots of a shard, in lockstep with the workers (CUDA backend)
};

// The walk task: an Elman controller drives a robot; fitness is the forward distance.
struct WalkSpec {
  std::string robot = "humanoid";     // a built-in robot (humanoid, quadruped) or a .robot file path
  std::string robot_file;             // or the text of a robot file (docs/ROBOTS.md); used when not empty
  int hidden = 16;                    // Elman hidden (and context) neurons
  float seconds = 10.0f;              // simulated episode length, s
  int control_every = 2;              // physics steps per controller step
  float fall_height_fraction = 0.5f;  // fallen when the torso is below this x its initial height
  Placement placement = Placement::kAuto;
};

// The goal task: walk toward a destination that only the controller's goal sensors reveal.
// Destinations are drawn from the job seed, one per trial, uniformly in the ring of radii
// [min_distance, max_distance] around the start; fitness is the mean over trials of the
// fraction of the initial distance closed (1: the torso ended on the destination).
struct GoalSpec {
  int trials = 1;             // episodes per individual, each toward its own destination
  float min_distance = 2.0f;  // m from the start
  float max_distance = 5.0f;  // m from the start
};

// Everything a user chooses about a job.
struct JobSpec {
  std::string task = "sphere";  // sphere, rastrigin, rosenbrock, ackley, walk, or goal
  int dimensions = 30;          // genome length L of an analytic task (walk: set by the network)
  WalkSpec walk;                // the robot, controller and episode of the walk and goal tasks
  GoalSpec goal;                // the goal task's destinations
  std::optional<float> lower;   // gene bounds; unset: the task's customary box
  std::optional<float> upper;
  InitDistribution init = InitDistribution::kUniform;
  std::optional<float> init_sigma;  // unset: (upper - lower) / 6
  EsParams es;
  std::int64_t generations = 100;       // budget: stop after this many generations
  std::optional<float> target_fitness;  // budget: stop once the best fitness reaches this
  std::optional<double> max_seconds;    // budget: stop after this much running time, s
  std::uint64_t seed = 1;
  Backend backend = Backend::kAuto;
  int threads = 0;  // CPU backend worker threads; 0: one per core
};

// Limits of the fields of JobSpec, quoted in error messages.
inline constexpr int kMaxPopulation = 1 << 24;
inline constexpr int kMaxDimensions = 1 << 28;
inline constexpr std::int64_t kMaxGenerations = (std::int64_t{1} << 31) - 1;
inline constexpr float kMaxBound = 1e18f;
inline constexpr int kMaxThreads = 1024;

// Rows of the genome matrix are padded to this many floats (128 bytes); see population.hpp.
inline constexpr int kRowAlignFloats = 32;

inline constexpr int kMaxHidden = 8192;
inline constexpr float kMaxEpisodeSeconds = 3600.0f;
inline constexpr double kMaxBudgetSeconds = 1e9;

inline constexpr int kMaxGoalTrials = 64;
inline constexpr float kMaxGoalDistance = 100.0f;  // m
// Controller inputs the goal task adds after the robot's sensors: the unit vector toward the
// destination in the torso's horizontal frame (forward, left) and its distance, m.
inline constexpr int kGoalSensors = 3;

// What a job's fitness measures.
enum class TaskKind {
  kAnalytic,  // an analytic function of the genome
  kWalk,      // forward distance walked by a robot under an Elman controller
  kGoal,      // progress of such a robot toward sensed destinations
};

// Whether the task runs robot episodes (the physics workers evaluate it).
inline bool is_robot_task(TaskKind k) { return k == TaskKind::kWalk || k == TaskKind::kGoal; }

// A goal task's destination, relative to the torso's starting position, m (z is up).
struct Destination {
  double x, y;
};

// A validated job: sizes derived, probabilities turned into integer thresholds.
struct JobModel {
  TaskKind kind;
  AnalyticFunction task;                    // kAnalytic only
  std::shared_ptr<const RobotModel> robot;  // robot tasks only
  ElmanShape controller;                    // robot tasks only: sensors (+ goal sensors) -> hidden -> actuators
  std::vector<Destination> destinations;    // kGoal only: one per trial
  int mu;                                   // parents
  int lambda;                               // offspring per generation
  int length;                               // genes per genome, L
  int row_stride;                           // floats between consecutive genomes (L rounded up to kRowAlignFloats)
  int slots;                                // genome rows held: mu + lambda + 1 (the champion's row is pinned)
  int elite_count;                          // floor(elite_fraction * mu)
  float lower, upper;
  InitDistribution init;
  float init_mean, init_sigma;
  float mutation_sigma;
  std::uint64_t crossover_threshold;  // a pair recombines when its 32-bit draw is below this
  std::uint64_t mutation_threshold;   // the rate p as a 32-bit threshold, p x 2^32; 0: no gene mutates
  // the same rate p as the geometric gaps between genes that fire (kernels/es/breed.hpp):
  // 1 / ln(1 - p), for p > 0
  float mutation_gap_scale;
  Shaping shaping;
  std::int64_t generations;
  std::optional<float> target_fitness;
  std::optional<double> max_seconds;
  std::uint64_t seed;
  Backend backend;
  int threads;
  JobSpec spec;  // what the user asked for, kept for provenance
};

// Checks every field of `spec` and derives the model; errors name the field, the value and the limit.
Expected<JobModel> compile_job(const JobSpec& spec);

// The lower-case names of the enum-valued fields, as specs, files and messages spell them.
inline constexpr std::pair<const char*, Shaping> kShapingNames[] = {{"minmax", Shaping::kMinMax},
                                                                    {"rank", Shaping::kRank}};
inline constexpr std::pair<const char*, InitDistribution> kInitNames[] = {{"uniform", InitDistribution::kUniform},
                                                                          {"normal", InitDistribution::kNormal}};
inline constexpr std::pair<const char*, Backend> kBackendNames[] = {
    {"auto", Backend::kAuto}, {"cpu", Backend::kCpu}, {"cuda", Backend::kCuda}};
inline constexpr std::pair<const char*, Placement> kPlacementNames[] = {
    {"auto", Placement::kAuto}, {"cpu", Placement::kCpu}, {"gpu", Placement::kGpu}};

// The value named `name` in `table`, if any.
template <class T, std::size_t N>
std::optional<T> from_name(std::string_view name, const std::pair<const char*, T> (&table)[N]) {
  for (const auto& [n, v] : table) {
    if (name == n) return v;
  }
  return std::nullopt;
}

// The names of `table`, "a, b, c", for messages.
template <class T, std::size_t N>
std::string names_of(const std::pair<const char*, T> (&table)[N]) {
  std::string names;
  for (const auto& [n, v] : table) names += (names.empty() ? "" : ", ") + std::string(n);
  return names;
}

// The name of `value` in `table`.
template <class T, std::size_t N>
const char* name_of(T value, const std::pair<const char*, T> (&table)[N]) {
  for (const auto& [n, v] : table) {
    if (v == value) return n;
  }
  return "unknown";
}

inline const char* shaping_name(Shaping s) { return name_of(s, kShapingNames); }
inline const char* init_distribution_name(InitDistribution d) { return name_of(d, kInitNames); }
inline const char* backend_name(Backend b) { return name_of(b, kBackendNames); }
inline const char* placement_name(Placement p) { return name_of(p, kPlacementNames); }

}  // namespace evo
