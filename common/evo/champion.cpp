#include "evo/champion.hpp"

#include <google/protobuf/util/json_util.h>

#include <nlohmann/json.hpp>

#include "evo/atomic_file.hpp"
#include "evo/spec_rules.hpp"

namespace evo {
namespace {

using nlohmann::json;

// The job of a champion: the compiled spec with a built-in robot's text in walk.robot_file.
v1::JobSpec self_contained(const JobModel& job) {
  v1::JobSpec spec = job.spec;
  if (is_robot_task(job.kind) && spec.walk().has_robot()) {
    if (const auto text = builtin_robot_text(spec.walk().robot()))
      spec.mutable_walk()->set_robot_file(std::string(*text));
  }
  return spec;
}

// A version-1 "job" in the mapping of version 2: the budget's fields move into "budget", and of walk.robot and
// walk.robot_file (both written, one empty) only the one in use stays.
json job_of_version_1(json job) {
  json budget = json::object();
  for (const char* key : {"generations", "target_fitness", "max_seconds"}) {
    if (job.contains(key)) {
      budget[key] = job[key];
      job.erase(key);
    }
  }
  job["budget"] = budget;
  if (job.contains("walk") && job["walk"].is_object()) {
    json& walk = job["walk"];
    const bool has_file =
        walk.contains("robot_file") && walk["robot_file"].is_string() && !walk["robot_file"].get<std::string>().empty();
    walk.erase(has_file ? "robot" : "robot_file");
  }
  return job;
}

// Clears the fields that the job does not read (unread_field): evo 0.1 wrote every part, whatever the task.
void clear_unread_fields(v1::JobSpec& spec) {
  for (const SpecField& f : spec_fields()) {
    if (!is_set(spec, f) || !unread_field(spec, f.path)) continue;
    google::protobuf::Message* m = &spec;
    for (const auto* parent : f.parents) m = m->GetReflection()->MutableMessage(m, parent);
    m->GetReflection()->ClearField(m, f.field);
  }
}

}  // namespace

const char* evo_version() { return EVO_VERSION; }

std::string format_champion(const JobModel& job, const ChampionRecord& r) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  std::string job_json;
  // a JobSpec always prints (it has no Any fields, the only ones that can fail)
  (void)google::protobuf::util::MessageToJsonString(self_contained(job), &job_json, options);
  json j = {{"format", "evo.champion"},
            {"version", kChampionFormatVersion},
            {"provenance", {{"evo_version", evo_version()}, {"job_id", r.job_id}}},
            {"job", json::parse(job_json)},
            {"backend", r.backend},
            {"generation", r.generation},
            {"fitness", r.fitness},
            {"genes", r.genes}};
  if (!r.norm.mean.empty()) j["observation"] = {{"mean", r.norm.mean}, {"scale", r.norm.scale}};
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
  if (j.is_discarded() || !j.is_object()) return invalid_argument(source + " is not a JSON object");
  if (j.value("format", "") != "evo.champion") return invalid_argument(source + ": format is not \"evo.champion\"");
  const int version = j.value("version", 0);
  if (version != 1 && version != kChampionFormatVersion) {
    return invalid_argument(source + ": version = " + std::to_string(version) + " is not supported: must be 1 or " +
                            std::to_string(kChampionFormatVersion) + " (this is evo " + evo_version() + ")");
  }
  try {
    ChampionRecord r;
    const json job = version == 1 ? job_of_version_1(j.at("job")) : j.at("job");
    google::protobuf::util::JsonParseOptions options;
    options.ignore_unknown_fields = false;
    if (const auto s = google::protobuf::util::JsonStringToMessage(job.dump(), &r.spec, options); !s.ok()) {
      return invalid_argument(source + ": job is not a JobSpec: " + std::string(s.message()));
    }
    if (version == 1) clear_unread_fields(r.spec);
    r.backend = j.at("backend").get<std::string>();
    r.generation = j.at("generation").get<std::int64_t>();
    r.fitness = j.at("fitness").get<float>();
    r.genes = j.at("genes").get<std::vector<float>>();
    r.job_id = j.at("provenance").value("job_id", "");
    if (j.contains("observation")) {
      r.norm.mean = j.at("observation").at("mean").get<std::vector<float>>();
      r.norm.scale = j.at("observation").at("scale").get<std::vector<float>>();
    }
    // the genome must be the one the recorded job evolves
    const auto compiled = compile_job(r.spec);
    if (!compiled) return invalid_argument(source + ": its job does not compile: " + compiled.status().message());
    if (static_cast<int>(r.genes.size()) != compiled->length) {
      return invalid_argument(source + ": genes has " + std::to_string(r.genes.size()) +
                              " values, the job's genome has " + std::to_string(compiled->length));
    }
    const bool normalised = is_robot_task(compiled->kind) && compiled->walk.normalize_observations;
    const auto inputs =
        static_cast<std::size_t>(compiled->controller.inputs - (compiled->walk.clock_hz > 0.0 ? kClockInputs : 0));
    if (normalised != !r.norm.mean.empty() ||
        (normalised && (r.norm.mean.size() != inputs || r.norm.scale.size() != inputs))) {
      return invalid_argument(source + ": observation has " + std::to_string(r.norm.mean.size()) + " means and " +
                              std::to_string(r.norm.scale.size()) + " scales, the job normalises " +
                              std::to_string(normalised ? inputs : 0) + " inputs");
    }
    r.spec = compiled->spec;
    return r;
  } catch (const json::exception& e) {
    return invalid_argument(source + ": " + e.what());
  }
}

}  // namespace evo
