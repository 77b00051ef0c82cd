#include "evo/champion.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace evo {
namespace {

using nlohmann::json;

Status io_error(const std::string& what, const std::string& path) {
  return {StatusCode::kUnavailable, what + " " + path + ": " + std::strerror(errno)};
}

json to_json(const JobSpec& s) {
  json es = {{"population", s.es.population},         {"offspring", s.es.offspring},
             {"crossover_rate", s.es.crossover_rate}, {"mutation_rate", s.es.mutation_rate},
             {"mutation_sigma", s.es.mutation_sigma}, {"elite_fraction", s.es.elite_fraction},
             {"shaping", shaping_name(s.es.shaping)}};
  json walk = {{"robot", s.walk.robot},
               {"hidden", s.walk.hidden},
               {"seconds", s.walk.seconds},
               {"control_every", s.walk.control_every},
               {"fall_height_fraction", s.walk.fall_height_fraction}};
  json j = {{"task", s.task},
            {"dimensions", s.dimensions},
            {"walk", walk},
            {"es", es},
            {"init", init_distribution_name(s.init)},
            {"generations", s.generations},
            {"seed", s.seed}};
  if (s.lower) j["lower"] = *s.lower;
  if (s.upper) j["upper"] = *s.upper;
  if (s.init_sigma) j["init_sigma"] = *s.init_sigma;
  if (s.target_fitness) j["target_fitness"] = *s.target_fitness;
  return j;
}

JobSpec spec_from_json(const json& j) {
  JobSpec s;
  s.task = j.at("task").get<std::string>();
  s.dimensions = j.at("dimensions").get<int>();
  const json& walk = j.at("walk");
  s.walk.robot = walk.at("robot").get<std::string>();
  s.walk.hidden = walk.at("hidden").get<int>();
  s.walk.seconds = walk.at("seconds").get<float>();
  s.walk.control_every = walk.at("control_every").get<int>();
  s.walk.fall_height_fraction = walk.at("fall_height_fraction").get<float>();
  const json& es = j.at("es");
  s.es.population = es.at("population").get<int>();
  s.es.offspring = es.at("offspring").get<int>();
  s.es.crossover_rate = es.at("crossover_rate").get<float>();
  s.es.mutation_rate = es.at("mutation_rate").get<float>();
  s.es.mutation_sigma = es.at("mutation_sigma").get<float>();
  s.es.elite_fraction = es.at("elite_fraction").get<float>();
  s.es.shaping = es.at("shaping").get<std::string>() == "rank" ? Shaping::kRank : Shaping::kMinMax;
  s.init = j.at("init").get<std::string>() == "normal" ? InitDistribution::kNormal : InitDistribution::kUniform;
  s.generations = j.at("generations").get<std::int64_t>();
  s.seed = j.at("seed").get<std::uint64_t>();
  if (j.contains("lower")) s.lower = j["lower"].get<float>();
  if (j.contains("upper")) s.upper = j["upper"].get<float>();
  if (j.contains("init_sigma")) s.init_sigma = j["init_sigma"].get<float>();
  if (j.contains("target_fitness")) s.target_fitness = j["target_fitness"].get<float>();
  return s;
}

}  // namespace

const char* evo_version() { return "0.1.0"; }

Status write_champion(const std::string& path, const ChampionRecord& r) {
  const json j = {{"format", "evo.champion"},     {"version", kChampionFormatVersion},
                  {"evo_version", evo_version()}, {"job", to_json(r.spec)},
                  {"backend", r.backend},         {"generation", r.generation},
                  {"fitness", r.fitness},         {"genes", r.genes}};
  const std::string text = j.dump(1) + "\n";
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return io_error("cannot create", tmp);
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const Status s = io_error("cannot write", tmp);
      ::close(fd);
      ::unlink(tmp.c_str());
      return s;
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const Status s = io_error("cannot flush", tmp);
    ::unlink(tmp.c_str());
    return s;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const Status s = io_error("cannot rename to", path);
    ::unlink(tmp.c_str());
    return s;
  }
  return Status::ok();
}

Expected<ChampionRecord> read_champion(const std::string& path) {
  std::ifstream in(path);
  if (!in) return io_error("cannot open", path);
  std::stringstream text;
  text << in.rdbuf();
  const json j = json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return invalid_argument(path + " is not valid JSON");
  if (j.value("format", "") != "evo.champion") return invalid_argument(path + ": format is not \"evo.champion\"");
  const int version = j.value("version", 0);
  if (version != kChampionFormatVersion) {
    return invalid_argument(path + ": version = " + std::to_string(version) + " is not supported: must be " +
                            std::to_string(kChampionFormatVersion));
  }
  try {
    ChampionRecord r;
    r.spec = spec_from_json(j.at("job"));
    r.backend = j.at("backend").get<std::string>();
    r.generation = j.at("generation").get<std::int64_t>();
    r.fitness = j.at("fitness").get<float>();
    r.genes = j.at("genes").get<std::vector<float>>();
    // the genome must be the one the recorded job evolves
    const auto job = compile_job(r.spec);
    if (!job) return invalid_argument(path + ": its job does not compile: " + job.status().message());
    if (static_cast<int>(r.genes.size()) != job->length) {
      return invalid_argument(path + ": genes has " + std::to_string(r.genes.size()) +
                              " values, the job's genome has " + std::to_string(job->length));
    }
    return r;
  } catch (const json::exception& e) {
    return invalid_argument(path + ": " + e.what());
  }
}

}  // namespace evo
