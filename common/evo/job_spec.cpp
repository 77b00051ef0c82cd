#include "evo/job_spec.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <optional>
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

// Whether a task runs robot episodes, by its name (is_robot_task, before the task is compiled).
bool robot_task_name(std::string_view task) { return task == "walk" || task == "goal"; }

template <Strategy S>
bool strategy_is(std::string_view strategy) {
  return strategy == strategy_name(S);
}

// The parts of a spec that only some jobs read: those whose `selector` field (task or es.strategy) has a value
// that `reads` accepts. The other jobs leave them without defaults and may not set them.
struct PartReaders {
  const char* part;
  const char* selector;
  bool (*reads)(std::string_view selected);
};
constexpr PartReaders kPartReaders[] = {
    // a robot's genome is its controller's
    {"dimensions", "task", [](std::string_view task) { return !robot_task_name(task); }},
    {"walk", "task", robot_task_name},
    {"goal", "task", [](std::string_view task) { return task == "goal"; }},
    {"physics", "task", robot_task_name},
    {"es.offspring", "es.strategy", strategy_is<Strategy::kGa>},
    {"es.crossover_rate", "es.strategy", strategy_is<Strategy::kGa>},
    {"es.mutation_rate", "es.strategy", strategy_is<Strategy::kGa>},
    {"es.mutation_sigma", "es.strategy", strategy_is<Strategy::kGa>},
    {"es.elite_fraction", "es.strategy", strategy_is<Strategy::kGa>},
    {"es.shaping", "es.strategy", strategy_is<Strategy::kGa>},
    {"es.openai", "es.strategy", strategy_is<Strategy::kOpenAiEs>},
    {"es.pgpe", "es.strategy", strategy_is<Strategy::kPgpe>}};

// The value of the selector at `path` ("task" or "es.strategy") in `spec`, or its default when it is unset.
std::string selected_value(const v1::JobSpec& spec, std::string_view path) {
  const std::string& value = path == "task" ? spec.task() : spec.es().strategy();
  return value.empty() ? find_spec_field(path)->rule->default_value() : value;
}

// The parts of a spec that its job does not read, left without defaults (all of a strategy's, for a name that
// is no strategy, which its rule refuses).
std::vector<std::string_view> unread_parts(const v1::JobSpec& spec) {
  std::vector<std::string_view> parts;
  for (const PartReaders& p : kPartReaders) {
    if (!p.reads(selected_value(spec, p.selector))) parts.push_back(p.part);
  }
  return parts;
}

// Refuses a set field that the job does not read.
Status check_fields_read(const v1::JobSpec& spec) {
  for (const SpecField& f : spec_fields()) {
    if (!is_set(spec, f)) continue;
    if (const auto unread = unread_field(spec, f.path)) {
      return invalid_argument(fmt::format("{} = {} {}", f.path, value_text(spec, f), unread->reason));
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

// The tries of each draw below: enough that a ring narrower than a hundredth of its radius keeps its
// rejection draw (a try lands in it with probability pi/4 (1 - (min/max)^2)), few enough to cost
// milliseconds, and bounded whatever the spec says.
constexpr std::uint32_t kRingTries = 4096;
constexpr std::uint32_t kDiskTries = 64;

// Uniform in the ring by rejection from the square around it; nothing when no try lands in the ring, as
// none can where the ring has zero width.
std::optional<Destination> ring_by_rejection(const v1::GoalSpec& g, std::uint64_t seed, std::uint32_t set,
                                             std::uint32_t trial) {
  const double lo = static_cast<double>(g.min_distance()) * g.min_distance();
  const double hi = static_cast<double>(g.max_distance()) * g.max_distance();
  for (std::uint32_t attempt = 0; attempt < kRingTries; ++attempt) {
    const Draw d = philox_draw(seed, set, trial, 0, Purpose::kGoal, attempt);
    const double x = (2.0 * unit_float(d.w[0]) - 1.0) * g.max_distance();
    const double y = (2.0 * unit_float(d.w[1]) - 1.0) * g.max_distance();
    const double r2 = x * x + y * y;
    if (r2 >= lo && r2 <= hi && r2 > 0.0) return Destination{x, y};
  }
  return std::nullopt;
}

// Uniform in the ring from a direction and a radius, for any width: the direction by rejection from the
// square into the unit disk (each try lands with probability pi/4 whatever the spec; (1, 0) if none does),
// the radius sqrt(lo^2 + u (hi^2 - lo^2)) with u in (0, 1]. Its draws follow the rejection draw's.
Destination ring_by_radius(const v1::GoalSpec& g, std::uint64_t seed, std::uint32_t set, std::uint32_t trial) {
  const double lo = static_cast<double>(g.min_distance()) * g.min_distance();
  const double hi = static_cast<double>(g.max_distance()) * g.max_distance();
  const Draw first = philox_draw(seed, set, trial, 0, Purpose::kGoal, kRingTries);
  const double u = 1.0 - unit_float(first.w[2]);
  const double radius = std::sqrt(lo + u * (hi - lo));
  for (std::uint32_t attempt = kRingTries; attempt < kRingTries + kDiskTries; ++attempt) {
    const Draw d = philox_draw(seed, set, trial, 0, Purpose::kGoal, attempt);
    const double x = 2.0 * unit_float(d.w[0]) - 1.0;
    const double y = 2.0 * unit_float(d.w[1]) - 1.0;
    const double r2 = x * x + y * y;
    if (r2 > 0.0 && r2 <= 1.0) {
      const double scale = radius / std::sqrt(r2);
      return {x * scale, y * scale};
    }
  }
  return {radius, 0.0};
}

}  // namespace

std::vector<Destination> draw_destinations(const v1::GoalSpec& g, std::uint64_t seed, std::uint32_t set, int count) {
  // only + * / and sqrt, no trigonometry, so every compiler draws the same points
  std::vector<Destination> out;
  for (int t = 0; t < count; ++t) {
    const auto trial = static_cast<std::uint32_t>(t);
    const std::optional<Destination> d = ring_by_rejection(g, seed, set, trial);
    out.push_back(d ? *d : ring_by_radius(g, seed, set, trial));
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

std::optional<UnreadField> unread_field(const v1::JobSpec& spec, std::string_view path) {
  for (const PartReaders& p : kPartReaders) {
    const std::string selected = selected_value(spec, p.selector);
    if (!is_under_any(path, {p.part}) || p.reads(selected)) continue;
    // the selector's values that read the part: "task \"walk\" or \"goal\""
    std::vector<std::string> readers;
    for (const std::string& choice : find_spec_field(p.selector)->rule->choices()) {
      if (p.reads(choice)) readers.push_back(fmt::format("\"{}\"", choice));
    }
    std::string names = readers.back();
    if (readers.size() > 1) {
      names = fmt::format("{} or {}", fmt::join(readers.begin(), readers.end() - 1, ", "), readers.back());
    }
    const bool defaulted = !is_set(spec, *find_spec_field(p.selector));
    return UnreadField{p.selector, fmt::format("applies to {} {} only, and this job's is \"{}\"{}", p.selector, names,
                                               selected, defaulted ? " (the default)" : "")};
  }
  return std::nullopt;
}

Expected<JobModel> compile_job(const v1::JobSpec& submitted) {
  JobModel m{};
  v1::JobSpec spec = submitted;
  const std::string task = selected_value(spec, "task");
  fill_spec_defaults(spec, unread_parts(spec));
  EVO_RETURN_IF_ERROR(check_spec_fields(spec));
  // on the spec as submitted, where an unset selector says that it takes its default
  EVO_RETURN_IF_ERROR(check_fields_read(submitted));
  EVO_RETURN_IF_ERROR(check_printable("name", spec.name()));
  EVO_RETURN_IF_ERROR(check_labels(spec.labels()));

  if (robot_task_name(task)) {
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
