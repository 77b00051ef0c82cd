#include "jobs/spec_convert.hpp"

#include <string>

namespace evo::jobs {
namespace {

Status check_labels(const v1::JobSpec& wire) {
  if (wire.labels_size() > kMaxLabels) {
    return invalid_argument("labels has " + std::to_string(wire.labels_size()) + " entries: must be at most " +
                            std::to_string(kMaxLabels));
  }
  for (const auto& [key, value] : wire.labels()) {
    const bool key_ok = !key.empty() && key.size() <= kMaxLabelKeyBytes &&
                        key.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789._-/") == std::string::npos;
    if (!key_ok) {
      const std::string shown = key.size() <= kMaxLabelKeyBytes ? key : key.substr(0, kMaxLabelKeyBytes) + "...";
      return invalid_argument("labels key \"" + shown + "\" is not valid: must be 1-" +
                              std::to_string(kMaxLabelKeyBytes) + " bytes of a-z 0-9 . _ - /");
    }
    if (value.size() > kMaxLabelValueBytes) {
      return invalid_argument("labels[\"" + key + "\"] has " + std::to_string(value.size()) +
                              " bytes: must be at most " + std::to_string(kMaxLabelValueBytes));
    }
  }
  return Status::ok();
}

// Maps an enum-valued string field (names in job_spec.hpp); empty takes `fallback`.
template <class T, std::size_t N>
Status pick(const char* field, const std::string& value, const std::pair<const char*, T> (&names)[N], T fallback,
            T& out) {
  if (value.empty()) {
    out = fallback;
    return Status::ok();
  }
  const std::optional<T> named = from_name(value, names);
  if (!named) {
    return invalid_argument(std::string(field) + " = \"" + value + "\" is not known: must be one of " +
                            names_of(names));
  }
  out = *named;
  return Status::ok();
}

Status convert_walk(const v1::WalkSpec& w, WalkSpec& out) {
  if (!w.robot_file().empty()) {
    if (!w.robot().empty()) {
      return invalid_argument("walk.robot = \"" + w.robot() +
                              "\" and walk.robot_file are both set: give a built-in name or a file's text, not both");
    }
    out.robot = "";
    out.robot_file = w.robot_file();
  } else if (!w.robot().empty()) {
    if (!builtin_robot(w.robot())) {
      return invalid_argument("walk.robot = \"" + w.robot() +
                              "\" is not a built-in robot: must be humanoid or quadruped, or send the text of a "
                              "robot file in walk.robot_file");
    }
    out.robot = w.robot();
  }
  if (w.has_hidden()) out.hidden = w.hidden();
  if (w.has_seconds()) out.seconds = w.seconds();
  if (w.has_control_every()) out.control_every = w.control_every();
  if (w.has_fall_height_fraction()) out.fall_height_fraction = w.fall_height_fraction();
  return pick("walk.placement", w.placement(), kPlacementNames, Placement::kAuto, out.placement);
}

}  // namespace

Expected<JobSpec> job_spec_from_proto(const v1::JobSpec& wire) {
  if (wire.name().size() > kMaxNameBytes) {
    return invalid_argument("name has " + std::to_string(wire.name().size()) + " bytes: must be at most " +
                            std::to_string(kMaxNameBytes));
  }
  EVO_RETURN_IF_ERROR(check_labels(wire));
  JobSpec s;
  if (!wire.task().empty()) s.task = wire.task();
  if (wire.has_dimensions()) s.dimensions = wire.dimensions();
  EVO_RETURN_IF_ERROR(convert_walk(wire.walk(), s.walk));
  if (wire.goal().has_trials()) s.goal.trials = wire.goal().trials();
  if (wire.goal().has_min_distance()) s.goal.min_distance = wire.goal().min_distance();
  if (wire.goal().has_max_distance()) s.goal.max_distance = wire.goal().max_distance();
  if (wire.has_lower()) s.lower = wire.lower();
  if (wire.has_upper()) s.upper = wire.upper();
  EVO_RETURN_IF_ERROR(pick("init", wire.init(), kInitNames, InitDistribution::kUniform, s.init));
  if (wire.has_init_sigma()) s.init_sigma = wire.init_sigma();

  const v1::EsParams& es = wire.es();
  if (es.has_population()) s.es.population = es.population();
  if (es.has_offspring()) s.es.offspring = es.offspring();
  if (es.has_crossover_rate()) s.es.crossover_rate = es.crossover_rate();
  if (es.has_mutation_rate()) s.es.mutation_rate = es.mutation_rate();
  if (es.has_mutation_sigma()) s.es.mutation_sigma = es.mutation_sigma();
  if (es.has_elite_fraction()) s.es.elite_fraction = es.elite_fraction();
  EVO_RETURN_IF_ERROR(pick("es.shaping", es.shaping(), kShapingNames, Shaping::kMinMax, s.es.shaping));

  const v1::Budget& budget = wire.budget();
  if (budget.has_generations()) s.generations = budget.generations();
  if (budget.has_target_fitness()) s.target_fitness = budget.target_fitness();
  if (budget.has_max_seconds()) s.max_seconds = budget.max_seconds();
  if (wire.has_seed()) s.seed = wire.seed();
  EVO_RETURN_IF_ERROR(pick("backend", wire.backend(), kBackendNames, Backend::kAuto, s.backend));
  if (wire.has_threads()) s.threads = wire.threads();
  return s;
}

}  // namespace evo::jobs
