#include "evo/job_spec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "evo/rng.hpp"
#include "evo/spec_rules.hpp"

namespace evo {
namespace {

template <class T>
Status out_of_range(const char* field, T value, const std::string& limit) {
  return invalid_argument(fmt::format("{} = {} is out of range: must be {}", field, value, limit));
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

// The value that `name` stands for in `table`; the spec's rules have already checked the name, so a miss
// means that the rule and the table disagree.
template <class T, std::size_t N>
Expected<T> named(const char* field, const std::string& name, const std::pair<const char*, T> (&table)[N]) {
  if (const std::optional<T> v = from_name(name, table)) return *v;
  return internal_error(fmt::format("{} = \"{}\" passed its rule but this build does not know it", field, name));
}

// Loads the robot, sizes the controller to it and takes the episode and physics settings.
Status compile_walk(const v1::WalkSpec& w, const v1::PhysicsSpec& physics, bool goal, JobModel& m) {
  if (!w.has_robot_file() && !builtin_robot_text(w.robot())) {
    return invalid_argument(
        fmt::format("walk.robot = {} is not a built-in robot: must be one of {}, or send the text of a robot file in "
                    "walk.robot_file",
                    quoted(w.robot()), builtin_robot_names()));
  }
  auto robot = w.has_robot_file() ? parse_robot(w.robot_file(), "walk.robot_file") : builtin_robot(w.robot());
  if (!robot) return robot.status();
  auto placement = named("walk.placement", w.placement(), kPlacementNames);
  if (!placement) return placement.status();
  m.placement = *placement;
  m.walk = walk_params(w);
  m.check = walk_check(w);
  m.physics = physics_params(physics);
  if (w.check().passes() > w.check().starts()) {
    return out_of_range("walk.check.passes", w.check().passes(),
                        fmt::format("at most walk.check.starts = {}", w.check().starts()));
  }
  m.kind = goal ? TaskKind::kGoal : TaskKind::kWalk;
  m.controller = {robot->sensor_count(), w.hidden(), robot->actuator_count()};
  if (goal) m.controller.inputs += kGoalSensors;
  if (m.walk.clock_hz > 0.0) m.controller.inputs += kClockInputs;
  const double max_genes = find_spec_field("dimensions")->rule->max();
  if (static_cast<double>(m.controller.genome_length()) > max_genes) {
    return out_of_range("walk.hidden", w.hidden(),
                        fmt::format("small enough that the genome has at most {} genes", max_genes));
  }
  m.length = static_cast<int>(m.controller.genome_length());
  m.robot = std::make_shared<const RobotModel>(std::move(*robot));
  return Status::ok();
}

Status compile_goal(const v1::GoalSpec& g, std::uint64_t seed, JobModel& m) {
  if (!(g.max_distance() >= g.min_distance())) {
    return out_of_range("goal.max_distance", g.max_distance(),
                        fmt::format("at least goal.min_distance = {}", g.min_distance()));
  }
  m.destinations = draw_destinations(g, seed, kEvolutionDestinations, g.trials());
  return Status::ok();
}

// The parts of EsParams that belong to one strategy: a job of another strategy leaves them without defaults and
// may not set them.
constexpr std::pair<const char*, Strategy> kStrategyParts[] = {
    {"es.offspring", Strategy::kGa},      {"es.crossover_rate", Strategy::kGa}, {"es.mutation_rate", Strategy::kGa},
    {"es.mutation_sigma", Strategy::kGa}, {"es.elite_fraction", Strategy::kGa}, {"es.shaping", Strategy::kGa},
    {"es.openai", Strategy::kOpenAiEs},   {"es.pgpe", Strategy::kPgpe}};

// The parts of a spec that a job does not use, left without defaults: the task's top-level parts, and the parts
// of the strategies other than `strategy` (all of them for a name that is no strategy, which its rule refuses).
std::vector<std::string_view> unused_parts(std::string_view task, std::string_view strategy) {
  std::vector<std::string_view> parts;
  if (task == "walk") {
    parts = {"goal", "dimensions"};  // a robot's genome length is its controller's
  } else if (task == "goal") {
    parts = {"dimensions"};
  } else {
    parts = {"walk", "goal", "physics"};
  }
  for (const auto& [part, owner] : kStrategyParts) {
    if (strategy != strategy_name(owner)) parts.push_back(part);
  }
  return parts;
}

// Refuses a field that the job's strategy does not have.
Status check_strategy_parts(const v1::JobSpec& spec) {
  for (const SpecField& f : spec_fields()) {
    if (!is_set(spec, f)) continue;
    for (const auto& [part, owner] : kStrategyParts) {
      if (spec.es().strategy() != strategy_name(owner) && is_under_any(f.path, {part})) {
        return invalid_argument(fmt::format("{} = {} applies to es.strategy \"{}\" only, and this job's is \"{}\"",
                                            f.path, value_text(spec, f), strategy_name(owner), spec.es().strategy()));
      }
    }
  }
  return Status::ok();
}

// The GA's sizes, rates as integer thresholds, and shaping.
Status compile_ga(v1::EsParams& es, JobModel& m) {
  m.mu = es.population();
  m.lambda = es.offspring() == 0 ? es.population() : es.offspring();
  es.set_offspring(m.lambda);
  m.slots = m.mu + m.lambda + 1;
  m.crossover_threshold = probability_threshold(es.crossover_rate());
  m.mutation_threshold = probability_threshold(es.mutation_rate());
  set_mutation_gap_scale(m);
  m.mutation_sigma = es.mutation_sigma();
  m.elite_count = static_cast<int>(std::floor(static_cast<double>(es.elite_fraction()) * m.mu));
  auto shaping = named("es.shaping", es.shaping(), kShapingNames);
  if (!shaping) return shaping.status();
  m.shaping = *shaping;
  return Status::ok();
}

// ClipUp's radius rule: the initial standard deviations have Euclidean length 15 max_speed (the ClipUp paper;
// pgpelib's train.py, EvoTorch's stdev_from_radius).
constexpr double kClipUpRadiusPerSpeed = 15.0;

// A distribution strategy's sizes (population / 2 mirrored pairs) and parameters, PGPE's derived defaults
// written into the spec.
Status compile_distribution(v1::EsParams& es, JobModel& m) {
  if (es.population() % 2 != 0) {
    return invalid_argument(fmt::format(
        "es.population = {} is odd: es.strategy \"{}\" evaluates mirrored pairs of samples, so it must be even",
        es.population(), es.strategy()));
  }
  m.mu = 1;
  m.lambda = es.population();
  m.slots = m.lambda + 2;
  if (m.strategy == Strategy::kOpenAiEs) {
    const v1::OpenAiEsParams& o = es.openai();
    m.openai = {o.sigma(), o.learning_rate(), o.weight_decay(), o.beta1(), o.beta2(), o.epsilon()};
    return Status::ok();
  }
  v1::PgpeParams& p = *es.mutable_pgpe();
  if (!p.has_center_learning_rate()) p.set_center_learning_rate(p.max_speed() / 2.0f);
  if (!p.has_stdev_init()) {
    const double radius = kClipUpRadiusPerSpeed * static_cast<double>(p.max_speed());
    p.set_stdev_init(static_cast<float>(radius / std::sqrt(static_cast<double>(m.length))));
    const SpecField& f = *find_spec_field("es.pgpe.stdev_init");
    if (!(p.stdev_init() > 0.0f && p.stdev_init() <= f.rule->max())) {
      return out_of_range("es.pgpe.stdev_init", p.stdev_init(),
                          limit_text(*f.rule) + " (unset, it is 15 * max_speed / sqrt(L))");
    }
  }
  m.pgpe = {p.stdev_init(), p.center_learning_rate(), p.max_speed(),
            p.momentum(),   p.stdev_learning_rate(),  p.stdev_max_change()};
  return Status::ok();
}

}  // namespace

std::vector<Destination> draw_destinations(const v1::GoalSpec& g, std::uint64_t seed, std::uint32_t set, int count) {
  // uniform in the ring by rejection from the square around it (no trigonometry, so every compiler draws the
  // same points)
  std::vector<Destination> out;
  const double lo = static_cast<double>(g.min_distance()) * g.min_distance();
  const double hi = static_cast<double>(g.max_distance()) * g.max_distance();
  for (int t = 0; t < count; ++t) {
    for (std::uint32_t attempt = 0;; ++attempt) {
      const Draw d = philox_draw(seed, set, static_cast<std::uint32_t>(t), 0, Purpose::kGoal, attempt);
      const double x = (2.0 * unit_float(d.w[0]) - 1.0) * g.max_distance();
      const double y = (2.0 * unit_float(d.w[1]) - 1.0) * g.max_distance();
      const double r2 = x * x + y * y;
      if (r2 >= lo && r2 <= hi && r2 > 0.0) {
        out.push_back({x, y});
        break;
      }
    }
  }
  return out;
}

Status check_label_key(const std::string& key) {
  const bool key_ok = !key.empty() && key.size() <= kMaxLabelKeyBytes &&
                      key.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789._-/") == std::string::npos;
  if (key_ok) return Status::ok();
  return invalid_argument(
      fmt::format("labels key {} is not valid: must be 1-{} bytes of a-z 0-9 . _ - /", quoted(key), kMaxLabelKeyBytes));
}

// free text that listings show (the name, label values) holds no control characters, which a terminal would act on
Status check_printable(std::string_view field, const std::string& value) {
  const std::size_t at = find_control_character(value);
  if (at == std::string::npos) return Status::ok();
  return invalid_argument(
      fmt::format("{} = {} has a control character at byte {}: must be printable text", field, quoted(value), at));
}

Status check_labels(const google::protobuf::Map<std::string, std::string>& labels) {
  if (labels.size() > static_cast<std::size_t>(kMaxLabels)) {
    return invalid_argument(fmt::format("labels has {} entries: must be at most {}", labels.size(), kMaxLabels));
  }
  for (const auto& [key, value] : labels) {
    EVO_RETURN_IF_ERROR(check_label_key(key));
    if (value.size() > kMaxLabelValueBytes) {
      return invalid_argument(
          fmt::format("labels[\"{}\"] has {} bytes: must be at most {}", key, value.size(), kMaxLabelValueBytes));
    }
    EVO_RETURN_IF_ERROR(check_printable(fmt::format("labels[\"{}\"]", key), value));
  }
  return Status::ok();
}

Expected<JobModel> compile_job(const v1::JobSpec& submitted) {
  JobModel m{};
  v1::JobSpec spec = submitted;
  const std::string task = spec.task().empty() ? find_spec_field("task")->rule->default_value() : spec.task();
  const std::string strategy =
      spec.es().strategy().empty() ? find_spec_field("es.strategy")->rule->default_value() : spec.es().strategy();
  fill_spec_defaults(spec, unused_parts(task, strategy));
  EVO_RETURN_IF_ERROR(check_spec_fields(spec));
  EVO_RETURN_IF_ERROR(check_strategy_parts(spec));
  EVO_RETURN_IF_ERROR(check_printable("name", spec.name()));
  EVO_RETURN_IF_ERROR(check_labels(spec.labels()));

  if (task == "walk" || task == "goal") {
    EVO_RETURN_IF_ERROR(compile_walk(spec.walk(), spec.physics(), task == "goal", m));
    if (task == "goal") EVO_RETURN_IF_ERROR(compile_goal(spec.goal(), spec.seed(), m));
  } else {
    const auto function = analytic_function_from_name(task);
    if (!function) return internal_error(fmt::format("task = \"{}\" passed its rule but is not a known task", task));
    m.kind = TaskKind::kAnalytic;
    m.task = *function;
    m.length = spec.dimensions();
  }
  m.row_stride = (m.length + kRowAlignFloats - 1) / kRowAlignFloats * kRowAlignFloats;

  v1::EsParams& es = *spec.mutable_es();
  auto strategy_value = named("es.strategy", es.strategy(), kStrategyNames);
  if (!strategy_value) return strategy_value.status();
  m.strategy = *strategy_value;
  EVO_RETURN_IF_ERROR(m.strategy == Strategy::kGa ? compile_ga(es, m) : compile_distribution(es, m));

  const double box = is_robot_task(m.kind) ? kWalkWeightBound : analytic_default_bound(m.task);
  m.lower = spec.has_lower() ? spec.lower() : static_cast<float>(-box);
  m.upper = spec.has_upper() ? spec.upper() : static_cast<float>(box);
  if (!(m.lower < m.upper)) {
    return invalid_argument(fmt::format("lower = {} is out of range: must be below upper = {}", m.lower, m.upper));
  }
  spec.set_lower(m.lower);
  spec.set_upper(m.upper);

  auto init = named("init", spec.init(), kInitNames);
  if (!init) return init.status();
  m.init = *init;
  m.init_mean = 0.5f * m.lower + 0.5f * m.upper;
  m.init_sigma = spec.has_init_sigma() ? spec.init_sigma() : (m.upper - m.lower) / 6.0f;
  if (!spec.has_init_sigma()) {
    // (upper - lower) / 6 of a box near the bounds' limit can overflow to infinity
    const SpecField& f = *find_spec_field("init_sigma");
    if (!(m.init_sigma > 0.0f && m.init_sigma <= f.rule->max())) {
      return out_of_range("init_sigma", m.init_sigma, "(upper - lower) / 6 " + limit_text(*f.rule));
    }
  }
  spec.set_init_sigma(m.init_sigma);

  m.generations = spec.budget().generations();
  if (spec.budget().has_target_fitness()) m.target_fitness = spec.budget().target_fitness();
  if (spec.budget().has_max_seconds()) m.max_seconds = spec.budget().max_seconds();
  m.seed = spec.seed();
  auto backend = named("backend", spec.backend(), kBackendNames);
  if (!backend) return backend.status();
  m.backend = *backend;
  m.threads = spec.threads();
  m.spec = std::move(spec);
  return m;
}

}  // namespace evo
