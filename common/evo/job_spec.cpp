#include "evo/job_spec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "evo/rng.hpp"

namespace evo {
namespace {

std::string str(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

Status out_of_range(const char* field, double value, const std::string& limit) {
  return invalid_argument(std::string(field) + " = " + str(value) + " is out of range: must be " + limit);
}

constexpr double kTwo32 = 4294967296.0;

// the 32-bit threshold below which a uniform word fires with probability p in [0, 1]
std::uint64_t probability_threshold(double p) {
  return static_cast<std::uint64_t>(std::llround(std::clamp(p, 0.0, 1.0) * kTwo32));
}

// The geometric gaps' scale (JobModel) for the rate that m.mutation_threshold stands for: 1 / ln(1 - p),
// -0 for p = 1 (every gap 0), and 0 for p = 0, where no gap is drawn.
void set_mutation_gap_scale(JobModel& m) {
  const double p = static_cast<double>(m.mutation_threshold) / kTwo32;
  m.mutation_gap_scale = p <= 0.0 ? 0.0f : static_cast<float>(1.0 / std::log1p(-p));
}

// Controller weights start in [-1, 1] unless the spec says otherwise.
constexpr double kWalkWeightBound = 1.0;

// Loads the robot and sizes the controller to it.
Status compile_walk(const WalkSpec& w, bool goal, JobModel& m) {
  auto robot = !w.robot_file.empty()    ? parse_robot(w.robot_file, "walk.robot_file")
               : is_robot_path(w.robot) ? load_robot(w.robot)
                                        : builtin_robot(w.robot);
  if (!robot) return robot.status();
  if (w.hidden < 1 || w.hidden > kMaxHidden) {
    return out_of_range("walk.hidden", w.hidden, "in [1, " + std::to_string(kMaxHidden) + "]");
  }
  if (!(w.seconds > 0.0f && w.seconds <= kMaxEpisodeSeconds)) {
    return out_of_range("walk.seconds", w.seconds, "in (0, 3600] s");
  }
  if (w.control_every < 1 || w.control_every > 1000) {
    return out_of_range("walk.control_every", w.control_every, "in [1, 1000] physics steps");
  }
  if (!(w.fall_height_fraction >= 0.0f && w.fall_height_fraction < 1.0f)) {
    return out_of_range("walk.fall_height_fraction", w.fall_height_fraction, "in [0, 1)");
  }
  m.kind = TaskKind::kWalk;
  m.controller = {robot->sensor_count(), w.hidden, robot->actuator_count()};
  if (goal) {
    m.kind = TaskKind::kGoal;
    m.controller.inputs += kGoalSensors;
  }
  if (m.controller.genome_length() > kMaxDimensions) {
    return out_of_range("walk.hidden", w.hidden,
                        "small enough that the genome has at most " + std::to_string(kMaxDimensions) + " genes");
  }
  m.length = static_cast<int>(m.controller.genome_length());
  m.robot = std::make_shared<const RobotModel>(std::move(*robot));
  return Status::ok();
}

// One destination per trial, uniform in the ring by rejection from the square around it (no
// trigonometry, so every compiler draws the same points).
Status compile_goal(const GoalSpec& g, std::uint64_t seed, JobModel& m) {
  if (g.trials < 1 || g.trials > kMaxGoalTrials) {
    return out_of_range("goal.trials", g.trials, "in [1, " + std::to_string(kMaxGoalTrials) + "]");
  }
  if (!(g.min_distance >= 0.0f && g.min_distance <= kMaxGoalDistance)) {
    return out_of_range("goal.min_distance", g.min_distance, "in [0, 100] m");
  }
  if (!(g.max_distance > 0.0f && g.max_distance <= kMaxGoalDistance && g.max_distance >= g.min_distance)) {
    return out_of_range("goal.max_distance", g.max_distance,
                        "in (0, 100] m and at least goal.min_distance = " + str(g.min_distance));
  }
  const double lo = static_cast<double>(g.min_distance) * g.min_distance;
  const double hi = static_cast<double>(g.max_distance) * g.max_distance;
  for (int t = 0; t < g.trials; ++t) {
    for (std::uint32_t attempt = 0;; ++attempt) {
      const Draw d = philox_draw(seed, 0, static_cast<std::uint32_t>(t), 0, Purpose::kGoal, attempt);
      const double x = (2.0 * unit_float(d.w[0]) - 1.0) * g.max_distance;
      const double y = (2.0 * unit_float(d.w[1]) - 1.0) * g.max_distance;
      const double r2 = x * x + y * y;
      if (r2 >= lo && r2 <= hi && r2 > 0.0) {
        m.destinations.push_back({x, y});
        break;
      }
    }
  }
  return Status::ok();
}

Status check_unit_interval(const char* field, float v) {
  if (!(v >= 0.0f && v <= 1.0f)) return out_of_range(field, v, "a probability in [0, 1]");
  return Status::ok();
}

}  // namespace

Expected<JobModel> compile_job(const JobSpec& spec) {
  JobModel m{};
  m.spec = spec;

  if (spec.task == "walk" || spec.task == "goal") {
    EVO_RETURN_IF_ERROR(compile_walk(spec.walk, spec.task == "goal", m));
    if (spec.task == "goal") EVO_RETURN_IF_ERROR(compile_goal(spec.goal, spec.seed, m));
  } else {
    const auto task = analytic_function_from_name(spec.task);
    if (!task) {
      return invalid_argument(
          "task = \"" + spec.task +
          "\" is not a known task: must be one of sphere, rastrigin, rosenbrock, ackley, walk, goal");
    }
    m.kind = TaskKind::kAnalytic;
    m.task = *task;
    if (spec.dimensions < 1 || spec.dimensions > kMaxDimensions) {
      return out_of_range("dimensions", spec.dimensions, "in [1, " + std::to_string(kMaxDimensions) + "]");
    }
    m.length = spec.dimensions;
  }
  m.row_stride = (m.length + kRowAlignFloats - 1) / kRowAlignFloats * kRowAlignFloats;

  const EsParams& es = spec.es;
  if (es.population < 2 || es.population > kMaxPopulation) {
    return out_of_range("es.population", es.population, "in [2, " + std::to_string(kMaxPopulation) + "]");
  }
  if (es.offspring < 0 || es.offspring > kMaxPopulation) {
    return out_of_range("es.offspring", es.offspring,
                        "in [1, " + std::to_string(kMaxPopulation) + "], or 0 for the population size");
  }
  m.mu = es.population;
  m.lambda = es.offspring == 0 ? es.population : es.offspring;
  m.slots = m.mu + m.lambda + 1;

  EVO_RETURN_IF_ERROR(check_unit_interval("es.crossover_rate", es.crossover_rate));
  EVO_RETURN_IF_ERROR(check_unit_interval("es.mutation_rate", es.mutation_rate));
  EVO_RETURN_IF_ERROR(check_unit_interval("es.elite_fraction", es.elite_fraction));
  if (!(es.mutation_sigma >= 0.0f && es.mutation_sigma <= kMaxBound)) {
    return out_of_range("es.mutation_sigma", es.mutation_sigma, "finite and in [0, 1e18]");
  }
  m.crossover_threshold = probability_threshold(es.crossover_rate);
  m.mutation_threshold = probability_threshold(es.mutation_rate);
  set_mutation_gap_scale(m);
  m.mutation_sigma = es.mutation_sigma;
  m.elite_count = static_cast<int>(std::floor(static_cast<double>(es.elite_fraction) * m.mu));
  m.shaping = es.shaping;

  const double box = is_robot_task(m.kind) ? kWalkWeightBound : analytic_default_bound(m.task);
  m.lower = spec.lower.value_or(static_cast<float>(-box));
  m.upper = spec.upper.value_or(static_cast<float>(box));
  if (!(std::fabs(m.lower) <= kMaxBound)) return out_of_range("lower", m.lower, "finite and in [-1e18, 1e18]");
  if (!(std::fabs(m.upper) <= kMaxBound)) return out_of_range("upper", m.upper, "finite and in [-1e18, 1e18]");
  if (!(m.lower < m.upper)) {
    return invalid_argument("lower = " + str(m.lower) + " is out of range: must be below upper = " + str(m.upper));
  }

  m.init = spec.init;
  m.init_mean = 0.5f * m.lower + 0.5f * m.upper;
  m.init_sigma = spec.init_sigma.value_or((m.upper - m.lower) / 6.0f);
  if (!(m.init_sigma > 0.0f && m.init_sigma <= kMaxBound)) {
    return out_of_range("init_sigma", m.init_sigma, "finite and in (0, 1e18]");
  }

  if (spec.generations < 1 || spec.generations > kMaxGenerations) {
    return out_of_range("budget.generations", static_cast<double>(spec.generations),
                        "in [1, " + std::to_string(kMaxGenerations) + "]");
  }
  m.generations = spec.generations;
  if (spec.target_fitness && !std::isfinite(*spec.target_fitness)) {
    return out_of_range("budget.target_fitness", *spec.target_fitness, "finite");
  }
  m.target_fitness = spec.target_fitness;
  if (spec.max_seconds && !(*spec.max_seconds > 0.0 && *spec.max_seconds <= kMaxBudgetSeconds)) {
    return out_of_range("budget.max_seconds", *spec.max_seconds, "in (0, 1e9] s");
  }
  m.max_seconds = spec.max_seconds;
  m.seed = spec.seed;
  m.backend = spec.backend;
  if (spec.threads < 0 || spec.threads > kMaxThreads) {
    return out_of_range("threads", spec.threads, "in [0, " + std::to_string(kMaxThreads) + "], 0 for one per core");
  }
  m.threads = spec.threads;
  return m;
}

}  // namespace evo
