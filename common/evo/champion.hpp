// The champion file: a self-describing JSON record of the best genome of a job.
//
//   {"format": "evo.champion", "version": 1,
//    "provenance": {"evo_version": "0.1.0", "job_id": "job-000042"},   (job_id empty outside evod)
//    "job": {"task": "walk", "walk": {"robot": "humanoid", "robot_file": "", ...}, "es": {...},
//            "seed": 1, ...the whole JobSpec...},
//    "robot": "humanoid", "controller": {"network": "elman", "inputs": 41, "hidden": 16, "outputs": 15},
//    "backend": "cpu", "generation": 87, "fitness": 1.234, "genes": [...]}
//
// "robot" and "controller" (walk jobs only) describe the genome for readers; an uploaded robot's
// description travels in job.walk.robot_file, so the file needs nothing else to be replayed.
//
// Numbers are written with enough digits to read back the same float bits.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "evo/job_spec.hpp"
#include "evo/status.hpp"

namespace evo {

inline constexpr int kChampionFormatVersion = 1;

// A champion as stored in its file.
struct ChampionRecord {
  JobSpec spec;             // the job that produced it (task, bounds, ES, seed)
  std::string backend;      // backend that ran the job: cpu or cuda
  std::int64_t generation;  // generation in which the genome was bred
  float fitness;            // its fitness on the job's task
  std::vector<float> genes;
  std::string job_id;  // the evod job that produced it; empty outside evod
};

// The file's text; `job` is the compiled record.spec (it names the robot and the network shape).
std::string format_champion(const ChampionRecord& record, const JobModel& job);

// Parses a champion file's text; `source` names it in errors.
Expected<ChampionRecord> parse_champion(const std::string& text, const std::string& source);

// Reads a champion file, checking its format, version and gene count.
Expected<ChampionRecord> read_champion(const std::string& path);

// The evo version that writes champion files.
const char* evo_version();

}  // namespace evo
