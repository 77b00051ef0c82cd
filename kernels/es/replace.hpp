// Replacement, statistics and the next generation's parent selection.
//
// One step over the pool (parents_in parents + offspring_in evaluated offspring):
//   rank      stable sort of descending_key(fitness); non-finite last
//   elitism   the elite_count best survive
//   roulette  mu - elite_count more survivors drawn, with replacement, from the whole
//             pool on the wheel of shaped fitness (select.hpp)
//   parents   survivors in rank order become the new parents (best first)
//   champion  the pool's best replaces the champion if it is better
//   stats     GenerationStats of the new parents (lane_sum.hpp order)
//   rows      the first lambda rows held by no parent and not the champion's become
//             the next offspring's rows
//   select    the next generation's pairs: roulette over the parents' wheel, crossover
//             gate and cut (plan_pair)
// Generation 0 is the same step with no parents in and the mu initial individuals as
// offspring, all of them elite.
#pragma once

#include <cstdint>

#include "es/population.hpp"
#include "evo/hd.hpp"
#include "evo/status.hpp"
#include "gpu/stream.hpp"

namespace evo::es {

// The shape of one replacement.
struct ReplaceArgs {
  int parents_in;    // pool entries [0, parents_in) are the current parents
  int offspring_in;  // entries [parents_in, parents_in + offspring_in) are offspring
  int elites;        // survivors kept by rank before the roulette
  std::uint32_t generation;
};

// Pool entry e's fitness and row: a parent's below parents_in, an offspring's from there.
EVO_HD float pool_fitness(const PopulationView& v, const ReplaceArgs& a, int e) {
  return e < a.parents_in ? v.parent_fitness[e] : v.offspring_fitness[e - a.parents_in];
}
EVO_HD std::int32_t pool_slot(const PopulationView& v, const ReplaceArgs& a, int e) {
  return e < a.parents_in ? v.parent_slot[e] : v.offspring_slot[e - a.parents_in];
}

// The replacement of generation g (after its offspring were evaluated), or of the initial population.
ReplaceArgs replace_args(const EsConstants& c, std::uint32_t g);

// Runs the step on the host; swaps the parent arrays of `v`.
void replace_ref(const EsConstants& c, PopulationView& v, const ReplaceArgs& a);

// What the CUDA step needs besides the view, set up once per job.
struct ReplaceCudaResources {
  void* sort_scratch = nullptr;  // CUB radix-sort temporary storage
  std::uint64_t sort_scratch_bytes = 0;
  bool fused = false;         // the whole step runs in one block's shared memory
  int grid_blocks = 0;        // otherwise, when > 0: the step runs on a cooperative grid of this many blocks
  bool shared_wheel = false;  // otherwise: the roulette wheel fits in the step block's shared memory
  // device address of mapped pinned host memory that receives a copy of each step's statistics
  // (so that the host reads them after a synchronisation, with no copy queued), or null
  GenerationStats* host_stats = nullptr;
};

// Bytes of sort scratch a job needs (allocate them, then call prepare_replace_cuda).
std::uint64_t replace_cuda_scratch_bytes(const EsConstants& c);

// Decides where the wheel lives and raises the kernel's shared-memory limit to match.
Status prepare_replace_cuda(const EsConstants& c, ReplaceCudaResources& r);

// Runs the step on the device, asynchronously on `stream`; swaps the parent arrays of `v`.
Status replace_cuda(const EsConstants& c, PopulationView& v, const ReplaceArgs& a, const ReplaceCudaResources& r,
                    gpu::Stream stream);

}  // namespace evo::es
