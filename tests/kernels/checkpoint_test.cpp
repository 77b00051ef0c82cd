// Checkpoints: an engine stopped at generation k, written to disk, read back and restored
// into a fresh engine ends bit for bit where the uninterrupted run ends; torn, corrupt and
// foreign files are refused, naming what is wrong.
#include "es/checkpoint.hpp"

#include <gtest/gtest.h>
#include <xxhash.h>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "es/engine.hpp"
#include "snapshot_compare.hpp"

namespace evo::es {
namespace {

using evo::testing::engine_or_die;
using evo::testing::expect_same_snapshot;
using evo::testing::expect_same_stats;
using evo::testing::TempDir;
using evo::testing::through_checkpoint;

constexpr int kGenerations = 60;

struct Case {
  std::string name;
  v1::JobSpec spec;
};

v1::JobSpec make(const char* task, int length, int mu, int lambda, Shaping shaping) {
  v1::JobSpec s;
  s.set_task(task);
  s.set_dimensions(length);
  s.mutable_es()->set_population(mu);
  s.mutable_es()->set_offspring(lambda);
  s.mutable_es()->set_shaping(shaping_name(shaping));
  s.mutable_es()->set_mutation_rate(0.05f);
  s.set_threads(2);
  return s;
}

// awkward sizes; mu > lambda leaves initial genomes in spare rows, lambda > mu the reverse
std::vector<Case> cases() {
  return {{"sphere_7_minmax_mu5_lambda9", make("sphere", 7, 5, 9, Shaping::kMinMax)},
          {"sphere_255_rank_mu31_lambda20", make("sphere", 255, 31, 20, Shaping::kRank)},
          {"rastrigin_7_rank_mu33_lambda9", make("rastrigin", 7, 33, 9, Shaping::kRank)},
          {"rastrigin_255_minmax_mu17_lambda40", make("rastrigin", 255, 17, 40, Shaping::kMinMax)},
          {"rastrigin_1_minmax_mu3_lambda2", make("rastrigin", 1, 3, 2, Shaping::kMinMax)}};
}

// An uninterrupted run: the state and statistics after every generation 0 .. kGenerations.
struct History {
  std::vector<Snapshot> state;
  std::vector<GenerationStats> stats;
};

History run_straight(const v1::JobSpec& spec) {
  History r;
  auto e = engine_or_die(spec, Backend::kCpu);
  auto stats = e->start();
  EXPECT_TRUE(stats);
  r.stats.push_back(*stats);
  r.state.push_back(*e->snapshot());
  for (int g = 1; g <= kGenerations; ++g) {
    stats = e->step();
    EXPECT_TRUE(stats);
    r.stats.push_back(*stats);
    r.state.push_back(*e->snapshot());
  }
  return r;
}

// Steps `e` from generation k to kGenerations, expecting every generation to match `straight`.
void expect_continues_like(Engine& e, int k, const History& straight, const std::string& what) {
  for (int g = k + 1; g <= kGenerations; ++g) {
    const auto stats = e.step();
    ASSERT_TRUE(stats) << stats.status().message();
    const std::string at = what + " generation " + std::to_string(g);
    expect_same_stats(straight.stats[static_cast<std::size_t>(g)], *stats, at);
    expect_same_snapshot(straight.state[static_cast<std::size_t>(g)], *e.snapshot(), at);
    if (::testing::Test::HasFailure()) return;  // one generation's report is enough
  }
}

TEST(Checkpoint, ResumedRunEndsBitIdenticalToTheUninterruptedOne) {
  const TempDir dir;
  for (const Case& c : cases()) {
    const History straight = run_straight(c.spec);
    for (int k : {0, 23}) {
      const std::string what = c.name + " resumed at " + std::to_string(k);
      // run to k, checkpoint, and read it back
      auto first = engine_or_die(c.spec, Backend::kCpu);
      ASSERT_TRUE(first->start());
      for (int g = 1; g <= k; ++g) ASSERT_TRUE(first->step());
      const Snapshot at_k = *first->snapshot();
      expect_same_snapshot(straight.state[static_cast<std::size_t>(k)], at_k, what + " before the checkpoint");
      const Snapshot back = through_checkpoint(at_k, dir.file(c.name + ".ckpt"));
      expect_same_snapshot(at_k, back, what + " read back");
      first.reset();  // the crash

      // a fresh engine takes the state and carries on
      auto resumed = engine_or_die(c.spec, Backend::kCpu);
      const Status restored = resumed->restore(back);
      ASSERT_TRUE(restored.is_ok()) << what << ": " << restored.message();
      expect_same_snapshot(at_k, *resumed->snapshot(), what + " right after restore");
      expect_continues_like(*resumed, k, straight, what);
      ASSERT_FALSE(HasFailure()) << what;
    }
  }
}

TEST(Checkpoint, RestoreIntoARunningEngineReplacesAllOfItsState) {
  // seven replacements (start and six generations) leave the parent arrays swapped, and
  // every row holds something
  const Case c = cases()[2];
  const History straight = run_straight(c.spec);
  auto e = engine_or_die(c.spec, Backend::kCpu);
  ASSERT_TRUE(e->start());
  for (int g = 0; g < 6; ++g) ASSERT_TRUE(e->step());
  ASSERT_TRUE(e->restore(straight.state[30]).is_ok());
  expect_continues_like(*e, 30, straight, c.name + " restored over generation 6");
  ASSERT_TRUE(e->restore(straight.state[0]).is_ok());
  expect_continues_like(*e, 0, straight, c.name + " restored back to generation 0");
}

TEST(Checkpoint, SnapshotsCoverEveryRowOnce) {
  for (const Case& c : cases()) {
    const JobModel m = evo::testing::compile_or_die(c.spec);
    const History straight = run_straight(c.spec);
    for (const Snapshot& s : straight.state) {
      std::multiset<int> rows(s.offspring_slot.begin(), s.offspring_slot.end());
      rows.insert(s.spare_slot.begin(), s.spare_slot.end());
      const std::set<int> parents(s.parent_slot.begin(), s.parent_slot.end());
      rows.insert(parents.begin(), parents.end());
      if (s.champion.slot >= 0 && !parents.count(s.champion.slot)) rows.insert(s.champion.slot);
      ASSERT_EQ(rows.size(), static_cast<std::size_t>(m.slots)) << c.name << " generation " << s.generation;
      ASSERT_EQ(std::set<int>(rows.begin(), rows.end()).size(), rows.size())
          << c.name << " generation " << s.generation;
      ASSERT_TRUE(check_snapshot(es_constants(m), s).is_ok()) << c.name << " generation " << s.generation;
    }
  }
}

// The bytes of a small checkpoint, the snapshot in it, and a file to write variants of it to.
struct SmallCheckpoint {
  TempDir dir;
  std::string path = dir.file("job.ckpt");
  Snapshot snapshot;
  std::string bytes;

  SmallCheckpoint() {
    auto e = engine_or_die(cases()[0].spec, Backend::kCpu);
    EXPECT_TRUE(e->start());
    for (int g = 0; g < 5; ++g) EXPECT_TRUE(e->step());
    snapshot = *e->snapshot();
    snapshot.task_state = {3.0, -0.0, 1e-300, std::numeric_limits<double>::quiet_NaN()};  // the task's, opaque here
    EXPECT_TRUE(write_checkpoint(path, snapshot).is_ok());
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }

  // The message of reading `variant` from the file (empty if it was accepted).
  std::string refusal(const std::string& variant) const {
    std::ofstream(path, std::ios::binary | std::ios::trunc).write(variant.data(), std::streamsize(variant.size()));
    const auto s = read_checkpoint(path);
    return s ? std::string() : s.status().message();
  }
};

TEST(Checkpoint, EveryFlippedByteIsRefusedNamingTheFile) {
  const SmallCheckpoint k;
  ASSERT_GT(k.bytes.size(), 200u);
  ASSERT_EQ(k.refusal(k.bytes), "");
  for (std::size_t i = 0; i < k.bytes.size(); ++i) {
    std::string flipped = k.bytes;
    flipped[i] = static_cast<char>(flipped[i] ^ 0x10);
    const std::string why = k.refusal(flipped);
    ASSERT_NE(why, "") << "byte " << i << " flipped was accepted";
    EXPECT_NE(why.find(k.path), std::string::npos) << why;
    if (i >= 24) {
      EXPECT_NE(why.find("is corrupt: its checksum is"), std::string::npos) << "byte " << i << ": " << why;
    }
  }
  std::string foreign = k.bytes;
  foreign[0] = 'X';
  EXPECT_NE(k.refusal(foreign).find("is not an evo checkpoint"), std::string::npos);
  std::string future = k.bytes;
  future[8] = 6;
  EXPECT_NE(k.refusal(future).find("format version 6, which this build does not read: must be 2 to 5"),
            std::string::npos)
      << k.refusal(future);
  std::string before_breeding_in_start = k.bytes;  // version 1 held the rows before breeding
  before_breeding_in_start[8] = 1;
  EXPECT_NE(k.refusal(before_breeding_in_start).find("format version 1"), std::string::npos);
}

// The 64-bit words at `offset` of `bytes`, little-endian.
std::uint64_t word_at(const std::string& bytes, std::size_t offset) {
  std::uint64_t w = 0;
  for (int b = 7; b >= 0; --b) w = w << 8 | static_cast<unsigned char>(bytes[offset + static_cast<std::size_t>(b)]);
  return w;
}

TEST(Checkpoint, NewFilesAreVersion5WithAnXxh3ChecksumAndReadBackBitForBit) {
  // XXH3-64 of no bytes, as xxHash 0.8 defines it (its output is frozen from 0.8 on)
  ASSERT_EQ(XXH3_64bits("", 0), 0x2D06800538D394C2ull);
  const SmallCheckpoint k;
  ASSERT_EQ(k.bytes.compare(0, 8, "EVOCKPT1"), 0);
  EXPECT_EQ(word_at(k.bytes, 8) & 0xFFFFFFFFu, 5u);
  EXPECT_EQ(word_at(k.bytes, 108) & 0xFFFFFFFFu, 0u);  // the GA's strategy code
  EXPECT_EQ(word_at(k.bytes, 16), k.bytes.size());
  const std::size_t n = k.bytes.size() - 8;
  EXPECT_EQ(word_at(k.bytes, n), XXH3_64bits(k.bytes.data(), n));
  const auto back = read_checkpoint(k.path);
  ASSERT_TRUE(back) << back.status().message();
  expect_same_snapshot(k.snapshot, *back, "version 5 read back");
  // the task's state is the last array: its count, then its doubles' bits, then the checksum
  ASSERT_EQ(word_at(k.bytes, n - 8 * 5), 4u);
  EXPECT_EQ(word_at(k.bytes, n - 8 * 4), 0x4008000000000000ull);  // 3.0
  EXPECT_EQ(word_at(k.bytes, n - 8 * 3), 0x8000000000000000ull);  // -0.0
}

// A checkpoint of format version 2, 3 or 4 as checkpoint.hpp documents them, written here field by
// field: version 4 is version 5 without task_state; version 3 is version 4 without the strategy, the
// centre's fitness and the five arrays after spare_genes; version 2's checksum is FNV-1a (64-bit),
// the others' XXH3-64.
class OldVersionFile {
 public:
  OldVersionFile(const Snapshot& s, std::uint32_t version) {
    bytes_ = "EVOCKPT1";
    u32(version);
    u32(0);
    u64(0);  // the file size, set at the end
    u64(static_cast<std::uint64_t>(s.generation));
    u32(static_cast<std::uint32_t>(s.champion.slot));
    f32(s.champion.fitness);
    u64(static_cast<std::uint64_t>(s.champion.generation));
    u64(static_cast<std::uint64_t>(s.stats.generation));
    u64(static_cast<std::uint64_t>(s.stats.evaluations));
    f32(s.stats.max);
    f32(s.stats.min);
    f64(s.stats.mean);
    f64(s.stats.std);
    u32(static_cast<std::uint32_t>(s.stats.finite));
    u32(static_cast<std::uint32_t>(s.stats.best_entry));
    f32(s.stats.best_ever);
    u64(static_cast<std::uint64_t>(s.stats.best_ever_generation));
    EXPECT_EQ(bytes_.size(), 108u);  // the documented offset of the strategy code (version 4 on)
    if (version >= 4) {
      EXPECT_EQ(s.strategy, evo::Strategy::kGa);
      u32(0);  // the GA's strategy code
      f32(s.stats.center_fitness);
    }
    array(s.parent_slot);
    array(s.parent_fitness);
    array(s.parent_genes);
    array(s.plan_a);
    array(s.plan_b);
    array(s.plan_cut);
    array(s.offspring_slot);
    array(s.offspring_fitness);
    array(s.offspring_genes);
    array(s.champion_genes);
    array(s.spare_slot);
    array(s.spare_genes);
    if (version >= 4) {
      array(s.center);
      array(s.stdev);
      array(s.velocity);
      array(s.adam_m);
      array(s.adam_v);
    }
    const std::uint64_t size = bytes_.size() + 8;
    for (int b = 0; b < 8; ++b) bytes_[16 + static_cast<std::size_t>(b)] = static_cast<char>(size >> (8 * b));
    u64(version == 2 ? fnv1a64(bytes_) : XXH3_64bits(bytes_.data(), bytes_.size()));
  }

  const std::string& bytes() const { return bytes_; }

  // 64-bit FNV-1a: offset basis 0xcbf29ce484222325, prime 0x100000001b3, xor then multiply.
  static std::uint64_t fnv1a64(const std::string& bytes) {
    std::uint64_t h = 0xcbf29ce484222325ull;
    for (char c : bytes) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
    return h;
  }

 private:
  void u32(std::uint32_t x) {
    for (int b = 0; b < 4; ++b) bytes_.push_back(static_cast<char>(x >> (8 * b)));
  }
  void u64(std::uint64_t x) {
    for (int b = 0; b < 8; ++b) bytes_.push_back(static_cast<char>(x >> (8 * b)));
  }
  void f32(float x) {
    std::uint32_t u = 0;
    std::memcpy(&u, &x, 4);
    u32(u);
  }
  void f64(double x) {
    std::uint64_t u = 0;
    std::memcpy(&u, &x, 8);
    u64(u);
  }
  template <class T>
  void array(const std::vector<T>& values) {
    static_assert(sizeof(T) == 4);
    u64(values.size());
    for (T v : values) {
      std::uint32_t u = 0;
      std::memcpy(&u, &v, 4);
      u32(u);
    }
  }

  std::string bytes_;
};

TEST(Checkpoint, Version2To4FilesAreStillRead) {
  // the FNV-1a of the test against its published values
  ASSERT_EQ(OldVersionFile::fnv1a64(""), 0xcbf29ce484222325ull);
  ASSERT_EQ(OldVersionFile::fnv1a64("a"), 0xaf63dc4c8601ec8cull);
  ASSERT_EQ(OldVersionFile::fnv1a64("foobar"), 0x85944171f73967e8ull);
  const SmallCheckpoint k;
  Snapshot without_task_state = k.snapshot;  // what the older versions cannot hold
  without_task_state.task_state.clear();
  const std::size_t task_state_bytes = 8 + 8 * k.snapshot.task_state.size();
  for (const std::uint32_t version : {2u, 3u, 4u}) {
    const std::string file = OldVersionFile(k.snapshot, version).bytes();
    // version 4 adds 8 bytes of scalars and 5 empty arrays (a GA's), version 5 the task's state
    ASSERT_EQ(file.size() + (version < 4 ? 8 + 5 * 8 : 0) + task_state_bytes, k.bytes.size()) << version;
    ASSERT_EQ(k.refusal(file), "") << "version " << version;
    const auto back = read_checkpoint(k.path);
    ASSERT_TRUE(back) << back.status().message();
    expect_same_snapshot(without_task_state, *back, "version " + std::to_string(version) + " read");
  }

  const std::string old = OldVersionFile(k.snapshot, 2).bytes();

  // its checksum is checked as FNV-1a, and a version 2 file relabelled 3 fails XXH3's
  std::string damaged = old;
  damaged[200] = static_cast<char>(damaged[200] ^ 0x01);
  EXPECT_NE(k.refusal(damaged).find("is corrupt: its checksum is"), std::string::npos) << k.refusal(damaged);
  EXPECT_NE(k.refusal(damaged).find("(FNV-1a 64, format version 2)"), std::string::npos) << k.refusal(damaged);
  std::string relabelled = old;
  relabelled[8] = 3;
  EXPECT_NE(k.refusal(relabelled).find("(XXH3-64, format version 3)"), std::string::npos) << k.refusal(relabelled);
}

TEST(Checkpoint, EveryTruncationIsRefused) {
  const SmallCheckpoint k;
  for (std::size_t n = 0; n < k.bytes.size(); ++n) {
    const std::string why = k.refusal(k.bytes.substr(0, n));
    ASSERT_NE(why, "") << "the first " << n << " bytes were accepted";
    EXPECT_NE(why.find(k.path + " is truncated: " + std::to_string(n) + " bytes"), std::string::npos) << why;
  }
  const std::string why = k.refusal(k.bytes + "x");
  EXPECT_NE(why.find("more than the " + std::to_string(k.bytes.size())), std::string::npos) << why;
  const auto missing = read_checkpoint(k.dir.file("missing.ckpt"));
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
}

TEST(Checkpoint, WritingReplacesTheFileAndLeavesNoTemporary) {
  const SmallCheckpoint k;
  auto e = engine_or_die(cases()[0].spec, Backend::kCpu);
  ASSERT_TRUE(e->start());
  ASSERT_TRUE(write_checkpoint(k.path, *e->snapshot()).is_ok());
  EXPECT_EQ(read_checkpoint(k.path)->generation, 0);
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(k.path).parent_path())) {
    EXPECT_EQ(entry.path().string(), k.path);
    ++files;
  }
  EXPECT_EQ(files, 1u);
  const Status s = write_checkpoint(k.dir.file("no/such/dir.ckpt"), *e->snapshot());
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("no/such/dir.ckpt"), std::string::npos) << s.message();
}

// The message of restoring `s` into a started engine of `spec`, and whether the engine
// kept its state.
std::string restore_refusal(const v1::JobSpec& spec, const Snapshot& s) {
  auto e = engine_or_die(spec, Backend::kCpu);
  EXPECT_TRUE(e->start());
  const Snapshot before = *e->snapshot();
  const Status st = e->restore(s);
  if (st.is_ok()) return "";
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  expect_same_snapshot(before, *e->snapshot(), "after a refused restore");
  return st.message();
}

TEST(Checkpoint, RestoreRefusesAnotherJobsSnapshotNamingTheField) {
  const v1::JobSpec spec = cases()[0].spec;  // mu 5, lambda 9, L 7
  auto e = engine_or_die(spec, Backend::kCpu);
  ASSERT_TRUE(e->start());
  ASSERT_TRUE(e->step());
  const Snapshot s = *e->snapshot();

  v1::JobSpec more_parents = spec;
  more_parents.mutable_es()->set_population(6);
  EXPECT_EQ(restore_refusal(more_parents, s), "snapshot: parent_slot has 5 values, the job needs mu = 6");
  v1::JobSpec more_offspring = spec;
  more_offspring.mutable_es()->set_offspring(10);
  EXPECT_EQ(restore_refusal(more_offspring, s), "snapshot: plan_a has 9 values, the job needs lambda = 10");
  v1::JobSpec longer = spec;
  longer.set_dimensions(8);
  EXPECT_EQ(restore_refusal(longer, s), "snapshot: parent_genes has 35 values, the job needs mu x L = 40");

  Snapshot far = s;
  far.parent_slot[2] = 15;
  EXPECT_EQ(restore_refusal(spec, far),
            "snapshot: parent_slot[2] = 15 is not a row of this job: must be in [0, slots = 15)");
  Snapshot negative = s;
  negative.offspring_slot[8] = -1;
  EXPECT_NE(restore_refusal(spec, negative).find("offspring_slot[8] = -1"), std::string::npos);
  Snapshot clash = s;
  clash.offspring_slot[0] = clash.parent_slot[0];
  EXPECT_NE(restore_refusal(spec, clash)
                .find("offspring_slot[0] = " + std::to_string(s.parent_slot[0]) + " is a row already held"),
            std::string::npos);
  Snapshot lost = s;
  lost.spare_slot.clear();
  lost.spare_genes.clear();
  ASSERT_FALSE(s.spare_slot.empty());  // the case has stale rows to lose
  EXPECT_NE(restore_refusal(spec, lost).find("is missing from spare_slot"), std::string::npos);
  Snapshot cut = s;
  cut.plan_cut[1] = 8;
  EXPECT_EQ(restore_refusal(spec, cut), "snapshot: plan_cut[1] = 8 is not in [1, L = 7]");
  Snapshot unranked = s;
  ASSERT_LT(s.parent_fitness[1], s.parent_fitness[0]);  // the case's best two parents differ
  std::swap(unranked.parent_fitness[0], unranked.parent_fitness[1]);
  EXPECT_NE(restore_refusal(spec, unranked).find("parent_fitness[1] = "), std::string::npos);
  EXPECT_NE(restore_refusal(spec, unranked).find("parents are stored best first"), std::string::npos);
  Snapshot late = s;
  late.generation = 2;
  EXPECT_EQ(restore_refusal(spec, late), "snapshot: stats.generation = 1 is not the snapshot's generation = 2");
  EXPECT_EQ(restore_refusal(spec, s), "");
}

}  // namespace
}  // namespace evo::es
