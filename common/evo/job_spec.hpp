// A job as the user describes it (evo.v1.JobSpec, proto/evo/v1/evo.proto), and as the engine runs it (JobModel).
//
// compile_job() is the one place where user input is checked: every later stage takes a
// JobModel and may assume its fields are in range (MuJoCo's spec -> model split). The defaults
// and limits of the spec's fields are their rules in the proto (spec_rules.hpp).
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
#include "evo/robot_task.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"

namespace evo {

// How fitness becomes roulette-wheel weight.
enum class Shaping {
  kMinMax,  // (f - min) / (max - min): the paper's standardisation
  kRank,    // linear rank: best of n finite gets n, worst gets 1
};

// The evolution strategy of a job (docs/ENGINE.md).
enum class Strategy {
  kGa,        // the paper's (mu + lambda) GA
  kOpenAiEs,  // OpenAI-ES: mirrored sampling, centred ranks, Adam with weight decay
  kPgpe,      // PGPE with symmetric sampling, centred ranks and ClipUp
};

// OpenAI-ES's parameters (evo.v1.OpenAiEsParams).
struct OpenAiEsParams {
  float sigma;          // std of the perturbations
  float learning_rate;  // Adam's step size
  float weight_decay;   // L2 coefficient added to the gradient
  float beta1, beta2;   // Adam's moment decays
  float epsilon;        // Adam's epsilon
};

// PGPE's and ClipUp's parameters (evo.v1.PgpeParams), derived defaults resolved.
struct PgpeParams {
  float stdev_init;            // initial std of every gene
  float center_learning_rate;  // ClipUp's step size alpha
  float max_speed;             // ClipUp's speed limit
  float momentum;              // ClipUp's momentum
  float stdev_learning_rate;   // learning rate of the stds
  float stdev_max_change;      // most relative change of a std a generation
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

// Where the controllers of a robot task run; results are the same bits either way.
enum class Placement {
  kAuto,  // the CPU on the CPU backend; on CUDA, the GPU where the Elman step would cost the workers
          // a measured share of their physics time (docs/PHYSICS.md, "Placement")
  kCpu,   // inside the physics workers, one Elman step per robot per control step
  kGpu,   // batched on the device for all robots of a shard, in lockstep with the workers (CUDA backend)
};

// Limits of a job's labels (JobSpec.labels), quoted in error messages; the other fields' limits are their
// rules (spec_rules.hpp).
inline constexpr int kMaxLabels = 32;
inline constexpr std::size_t kMaxLabelKeyBytes = 63;
inline constexpr std::size_t kMaxLabelValueBytes = 256;

// A label key's rule: 1 to kMaxLabelKeyBytes bytes of a-z 0-9 . _ - /; the error names the key.
Status check_label_key(const std::string& key);

// A job's labels against their limits (at most kMaxLabels, each key by check_label_key, values at most
// kMaxLabelValueBytes of text without control characters), at submission and when they are edited.
Status check_labels(const google::protobuf::Map<std::string, std::string>& labels);

// Rows of the genome matrix are padded to this many floats (128 bytes); see population.hpp.
inline constexpr int kRowAlignFloats = 32;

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
  PhysicsParams physics;                    // robot tasks only: the ODE world
  WalkParams walk;                          // robot tasks only: the episodes
  WalkCheck check;                          // robot tasks only: what walking means (replays, gait reports)
  Placement placement;                      // robot tasks only: where the controllers run
  Strategy strategy;
  OpenAiEsParams openai;  // kOpenAiEs only
  PgpeParams pgpe;        // kPgpe only
  int mu;                 // parents (the distribution strategies: 1, the centre)
  int lambda;             // offspring per generation (the distribution strategies: samples)
  int length;             // genes per genome, L
  int row_stride;         // floats between consecutive genomes (L rounded up to kRowAlignFloats)
  // genome rows held: mu + lambda + 1 (the champion's row is pinned); the distribution strategies: lambda + 2
  // (the samples, the centre's row and the champion's)
  int slots;
  int elite_count;  // floor(elite_fraction * mu); the GA's, as are the fields to shaping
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
  // the spec with every default filled in and the derived gene bounds, init_sigma and offspring written
  // into it: it states the whole job (job records and champion files hold it)
  v1::JobSpec spec;
};

// Checks every field of `spec` and derives the model; errors name the field, the value and the limit.
Expected<JobModel> compile_job(const v1::JobSpec& spec);

// A field of a spec that its job does not read: a part that only some tasks or strategies read (`walk` the robot
// tasks, `dimensions` the analytic ones, `es.openai` OpenAI-ES, ...). compile_job refuses such a field when it is
// set, and leaves it without a default.
struct UnreadField {
  std::string_view selector;  // the field whose value decides: "task" or "es.strategy"
  // why: "applies to task \"walk\" or \"goal\" only, and this job's is \"sphere\"", with " (the default)" when the
  // selector is unset
  std::string reason;
};

// Whether the job of `spec` reads the ruled field at `path` ("walk.hidden"): nullopt when it does.
std::optional<UnreadField> unread_field(const v1::JobSpec& spec, std::string_view path);

// The sets of destinations a goal job draws: evolution's (JobModel::destinations), and the walking check's,
// apart from them.
inline constexpr std::uint32_t kEvolutionDestinations = 0;
inline constexpr std::uint32_t kCheckDestinations = 1;

// `count` destinations of set `set`, uniform in the goal ring of `g` around the start, from the job seed.
std::vector<Destination> draw_destinations(const v1::GoalSpec& g, std::uint64_t seed, std::uint32_t set, int count);

// The lower-case names of the enum-valued fields, as specs, files and messages spell them.
inline constexpr std::pair<const char*, Strategy> kStrategyNames[] = {
    {"ga", Strategy::kGa}, {"openai-es", Strategy::kOpenAiEs}, {"pgpe", Strategy::kPgpe}};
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

inline const char* strategy_name(Strategy s) { return name_of(s, kStrategyNames); }
inline const char* shaping_name(Shaping s) { return name_of(s, kShapingNames); }
inline const char* init_distribution_name(InitDistribution d) { return name_of(d, kInitNames); }
inline const char* backend_name(Backend b) { return name_of(b, kBackendNames); }
inline const char* placement_name(Placement p) { return name_of(p, kPlacementNames); }

}  // namespace evo
