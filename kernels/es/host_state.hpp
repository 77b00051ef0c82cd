// Host arrays behind a PopulationView: the CPU backend's state, and the CUDA backend's
// host mirror for snapshots.
#pragma once

#include <cstdint>
#include <vector>

#include "es/population.hpp"
#include "es/stats.hpp"

namespace evo::es {

// Host arrays for every field of a PopulationView.
struct HostState {
  explicit HostState(const EsConstants& c);
  HostState(const HostState&) = delete;  // view points into the vectors
  HostState& operator=(const HostState&) = delete;

  std::vector<float> genes, parent_fitness, offspring_fitness;
  std::vector<std::int32_t> parent_slot, plan, offspring_slot, entries, counts, slot_used;
  std::vector<std::uint32_t> keys;
  std::vector<std::uint64_t> prefix;
  Champion champion = no_champion();
  GenerationStats stats{};
  PopulationView view{};
};

}  // namespace evo::es
