// Checkpoint files: an engine's Snapshot on disk, so that a job resumes after a crash
// exactly as if never interrupted (Engine::restore), on either backend.
//
// Format (version 5), every number little-endian, no padding:
//
//   offset  size  field
//        0     8  magic "EVOCKPT1"
//        8     4  u32 format version (5)
//       12     4  u32 reserved, 0
//       16     8  u64 file size in bytes, this header and the checksum included
//       24     8  i64 generation
//       32    16  champion: i32 slot, f32 fitness, i64 generation
//       48    60  stats: i64 generation, i64 evaluations, f32 max, f32 min, f64 mean, f64 std,
//                 i32 finite, i32 best_entry, f32 best_ever, i64 best_ever_generation
//      108     4  u32 strategy: 0 ga, 1 openai-es, 2 pgpe
//      112     4  f32 stats.center_fitness
//      116        the arrays of Snapshot, each a u64 element count then its elements
//                 (i32 or f32, 4 bytes each; f64 for task_state), in this order: parent_slot,
//                 parent_fitness, parent_genes, plan_a, plan_b, plan_cut, offspring_slot,
//                 offspring_fitness, offspring_genes, champion_genes, spare_slot, spare_genes,
//                 center, stdev, velocity, adam_m, adam_v, task_state (the GA's first twelve,
//                 the distribution strategies' next five, a strategy's others empty; then the
//                 task evaluator's state, empty for tasks that keep none)
//    end-8     8  u64 XXH3-64 (xxHash 0.8's XXH3_64bits, no seed) of every byte before it
//
// Versions 2 to 4 are still read. Version 4 is version 5 without task_state: a robot job that
// normalises its observations cannot resume from it (its running statistics are missing), and
// restore says so. Versions 2 and 3 hold GA jobs only: version 3 is version 4 without
// the strategy, the centre's fitness (NaN for the GA) and the last five arrays; version 2
// is version 3 with the FNV-1a (64-bit) of every byte before it in place of XXH3-64, which
// hashes many times faster. Version 1 held the rows before breeding (a snapshot is taken
// after the next generation's offspring were bred, so offspring_genes are those offspring),
// and is refused.
//
// Floats are stored as their IEEE-754 bits, so NaNs and -0 survive. The file does not
// name its job: whoever keeps it keeps the job spec beside it, and restore checks sizes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "es/engine.hpp"
#include "evo/status.hpp"

namespace evo::es {

inline constexpr char kCheckpointMagic[8] = {'E', 'V', 'O', 'C', 'K', 'P', 'T', '1'};
inline constexpr std::uint32_t kCheckpointVersion = 5;        // what encode_checkpoint writes
inline constexpr std::uint32_t kOldestCheckpointVersion = 2;  // the oldest that decode_checkpoint reads

// The checkpoint file's bytes for a snapshot.
std::string encode_checkpoint(const Snapshot& s);

// The snapshot in a checkpoint file's bytes, of any version from kOldestCheckpointVersion on;
// `name` (the file) is quoted in errors, which say what is wrong: magic, version, size,
// checksum, or an array that overruns the file.
Expected<Snapshot> decode_checkpoint(std::string_view bytes, const std::string& name);

// Writes the snapshot to `path` atomically and durably (evo/atomic_file.hpp).
Status write_checkpoint(const std::string& path, const Snapshot& s);

// Reads and checks a checkpoint file; restore then checks it against the job.
Expected<Snapshot> read_checkpoint(const std::string& path);

}  // namespace evo::es
