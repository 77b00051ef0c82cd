#include "evo/champion.hpp"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "evo/atomic_file.hpp"

namespace evo {
namespace {

using nlohmann::json;

json to_json(const JobSpec& s) {
  json es = {{"population", s.es.population},         {"offspring", s.es.offspring},
             {"crossover_rate", s.es.crossover_rate}, {"mutation_rate", s.es.mutation_rate},
             {"mutation_sigma", s.es.mutation_sigma}, {"elite_fraction", s.es.elite_fraction},
             {"shaping", shaping_name(s.es.shaping)}};
  json walk = {{"robot", s.walk.robot},
               {"robot_file", s.walk.robot_file},
               {"hidden", s.walk.hidden},
               {"seconds", s.walk.seconds},
               {"control_every", s.walk.control_every},
               {"fall_height_fraction", s.walk.fall_height_fraction},
               {"placement", placement_name(s.walk.placement)}};
  json goal = {{"trials", s.goal.trials}, {"min_distance", s.goal.min_distance}, {"max_distance", s.goal.max_distance}};
  json j = {{"task", s.task},
            {"dimensions", s.dimensions},
            {"walk", walk},
            {"goal", goal},
            {"es", es},
            {"init", init_distribution_name(s.init)},
            {"generations", s.generations},
            {"seed", s.seed}};
  if (s.lower) j["lower"] = *s.lower;
  if (s.upper) j["upper"] = *s.upper;
  if (s.init_sigma) j["init_sigma"] = *s.init_sigma;
  if (s.target_fitness) j["target_fitness"] = *s.target_fitness;
  if (s.max_seconds) j["max_seconds"] = *s.max_seconds;
  return j;
}

// The value a field names; an unknown name is an error that names the field and the choices.
template <class T, std::size_t N>
T named(const std::string& name, const char* field, const std::pair<const char*, T> (&table)[N]) {
  const std::optional<T> v = from_name(name, table);
  if (!v) {
    throw std::invalid_argument(std::string(field) + " = \"" + name + "\" is not one of " + names_of(table));
  }
  return *v;
}

JobSpec spec_from_json(const json& j) {
  JobSpec s;
  s.task = j.at("task").get<std::string>();
  s.dimensions = j.at("dimensions").get<int>();
  const json& walk = j.at("walk");
  s.walk.robot = walk.at("robot").get<std::string>();
  s.walk.robot_file = walk.value("robot_file", "");
  s.walk.placement = named(walk.value("placement", "auto"), "job.walk.placement", kPlacementNames);
  s.walk.hidden = walk.at("hidden").get<int>();
  s.walk.seconds = walk.at("seconds").get<float>();
  s.walk.control_every = walk.at("control_every").get<int>();
  s.walk.fall_height_fraction = walk.at("fall_height_fraction").get<float>();
  if (j.contains("goal")) {
    const json& goal = j.at("goal");
    s.goal.trials = goal.at("trials").get<int>();
    s.goal.min_distance = goal.at("min_distance").get<float>();
    s.goal.max_distance = goal.at("max_distance").get<float>();
  }
  const json& es = j.at("es");
  s.es.population = es.at("population").get<int>();
  s.es.offspring = es.at("offspring").get<int>();
  s.es.crossover_rate = es.at("crossover_rate").get<float>();
  s.es.mutation_rate = es.at("mutation_rate").get<float>();
  s.es.mutation_sigma = es.at("mutation_sigma").get<float>();
  s.es.elite_fraction = es.at("elite_fraction").get<float>();
  s.es.shaping = named(es.at("shaping").get<std::string>(), "job.es.shaping", kShapingNames);
  s.init = named(j.at("init").get<std::string>(), "job.init", kInitNames);
  s.generations = j.at("generations").get<std::int64_t>();
  s.seed = j.at("seed").get<std::uint64_t>();
  if (j.contains("lower")) s.lower = j["lower"].get<float>();
  if (j.contains("upper")) s.upper = j["upper"].get<float>();
  if (j.contains("init_sigma")) s.init_sigma = j["init_sigma"].get<float>();
  if (j.contains("target_fitness")) s.target_fitness = j["target_fitness"].get<float>();
  if (j.contains("max_seconds")) s.max_seconds = j["max_seconds"].get<double>();
  return s;
}

}  // namespace

const char* evo_version() { return "0.1.0"; }

std::string format_champion(const ChampionRecord& r, const JobModel& job) {
  json j = {{"format", "evo.champion"},
            {"version", kChampionFormatVersion},
            {"provenance", {{"evo_version", evo_version()}, {"job_id", r.job_id}}},
            {"job", to_json(r.spec)},
            {"backend", r.backend},
            {"generation", r.generation},
            {"fitness", r.fitness},
            {"genes", r.genes}};
  // what the genome is, in words, for readers of the file (compile_job derives it again on reading)
  if (is_robot_task(job.kind)) {
    j["robot"] = job.robot->name;
    j["controller"] = {{"network", "elman"},
                       {"inputs", job.controller.inputs},
                       {"hidden", job.controller.hidden},
                       {"outputs", job.controller.outputs}};
  }
  return j.dump(1) + "\n";
}

Expected<ChampionRecord> read_champion(const std::string& path) {
  auto text = read_file(path);
  if (!text) return text.status();
  return parse_champion(*text, path);
}

Expected<ChampionRecord> parse_champion(const std::string& text, const std::string& source) {
  const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return invalid_argument(source + " is not valid JSON");
  if (j.value("format", "") != "evo.champion") return invalid_argument(source + ": format is not \"evo.champion\"");
  const int version = j.value("version", 0);
  if (version != kChampionFormatVersion) {
    return invalid_argument(source + ": version = " + std::to_string(version) + " is not supported: must be " +
                            std::to_string(kChampionFormatVersion));
  }
  try {
    ChampionRecord r;
    r.spec = spec_from_json(j.at("job"));
    r.backend = j.at("backend").get<std::string>();
    r.generation = j.at("generation").get<std::int64_t>();
    r.fitness = j.at("fitness").get<float>();
    r.genes = j.at("genes").get<std::vector<float>>();
    r.job_id = j.at("provenance").value("job_id", "");
    // the genome must be the one the recorded job evolves
    const auto job = compile_job(r.spec);
    if (!job) return invalid_argument(source + ": its job does not compile: " + job.status().message());
    if (static_cast<int>(r.genes.size()) != job->length) {
      return invalid_argument(source + ": genes has " + std::to_string(r.genes.size()) +
                              " values, the job's genome has " + std::to_string(job->length));
    }
    return r;
  } catch (const json::exception& e) {
    return invalid_argument(source + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    return invalid_argument(source + ": " + e.what());
  }
}

}  // namespace evo
