// The champion file: a self-describing JSON record of the best genome of a job.
//
//   {"format": "evo.champion", "version": 1, "evo_version": "0.1.0",
//    "task": "sphere", "dimensions": 30, "lower": -5.12, "upper": 5.12,
//    "es": {...the job's EsParams...}, "seed": 1, "backend": "cuda",
//    "generation": 87, "fitness": -0.0123, "genes": [30 numbers]}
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
};

// Writes `record` to `path` atomically (temporary file, fsync, rename).
Status write_champion(const std::string& path, const ChampionRecord& record);

// Reads a champion file, checking its format, version and gene count.
Expected<ChampionRecord> read_champion(const std::string& path);

// The evo version that writes champion files.
const char* evo_version();

}  // namespace evo
