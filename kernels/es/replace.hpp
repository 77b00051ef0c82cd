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
#include <cstring>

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

// What each CUDA step leaves in mapped pinned host memory for the host to poll: its statistics
// as raw words, the number the host gave the step, and a check over both. They are stored with
// no fence (a system-wide one cost the step about a microsecond), so they may reach the host in
// any order: the host takes a report whose sequence is its step's and whose check holds.
struct StepReport {
  static constexpr int kStatsWords = (sizeof(GenerationStats) + 7) / 8;
  std::uint64_t stats[kStatsWords];
  std::uint64_t sequence;
  std::uint64_t check;
};

// splitmix64's finaliser: every bit of z moves about half of the result's.
EVO_HD std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// The check of a report's sequence and statistics words: a report caught half written, some
// words still the step's before, fails it but for a chance of about 2^-64.
EVO_HD std::uint64_t report_check(const StepReport& r) {
  std::uint64_t h = mix64(r.sequence);
  for (int i = 0; i < StepReport::kStatsWords; ++i) h = mix64(h ^ r.stats[i]);
  return h;
}

// Whether r is all of step `sequence`'s report: its number, and a check that holds over its words.
EVO_HD bool is_report_of(const StepReport& r, std::uint64_t sequence) {
  return r.sequence == sequence && r.check == report_check(r);
}

// The report of `stats` as step `sequence`.
EVO_HD StepReport make_report(const GenerationStats& stats, std::uint64_t sequence) {
  StepReport r{};
  memcpy(r.stats, &stats, sizeof stats);
  r.sequence = sequence;
  r.check = report_check(r);
  return r;
}

// The statistics a report holds.
EVO_HD GenerationStats reported_stats(const StepReport& r) {
  GenerationStats s;
  memcpy(&s, r.stats, sizeof s);
  return s;
}

// What the CUDA step needs besides the view, set up once per job.
struct ReplaceCudaResources {
  void* sort_scratch = nullptr;  // CUB radix-sort temporary storage, or the grid step's; zeroed before the first step
  std::uint64_t sort_scratch_bytes = 0;
  bool fused = false;                 // the whole step runs in one block's shared memory
  int grid_blocks = 0;                // otherwise, when > 0: the step runs on a cooperative grid of this many blocks
  bool shared_wheel = false;          // otherwise: the roulette wheel fits in the step block's shared memory
  StepReport* host_report = nullptr;  // device address of the job's mapped StepReport
};

// Bytes of sort scratch a job needs (allocate them, then call prepare_replace_cuda).
std::uint64_t replace_cuda_scratch_bytes(const EsConstants& c);

// Decides where the wheel lives and raises the kernel's shared-memory limit to match.
Status prepare_replace_cuda(const EsConstants& c, ReplaceCudaResources& r);

// Runs the step on the device, asynchronously on `stream`, reporting it as `sequence` in
// r.host_report; swaps the parent arrays of `v`.
Status replace_cuda(const EsConstants& c, PopulationView& v, const ReplaceArgs& a, const ReplaceCudaResources& r,
                    std::uint64_t sequence, gpu::Stream stream);

}  // namespace evo::es
