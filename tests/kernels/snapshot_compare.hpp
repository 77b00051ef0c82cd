// Bit-for-bit comparison of two engine snapshots.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "es/checkpoint.hpp"
#include "es/engine.hpp"
#include "evo/job_spec.hpp"
#include "temp_dir.hpp"

namespace evo::testing {

// Index of the first element whose bytes differ, or -1.
template <class T>
long first_difference(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return static_cast<long>(i);
  }
  return -1;
}

#define EVO_EXPECT_SAME_BITS(field)                                                                       \
  do {                                                                                                    \
    const long at = first_difference(a.field, b.field);                                                   \
    EXPECT_EQ(at, -1) << what << ": " #field " differs at " << at << " (sizes " << a.field.size() << ", " \
                      << b.field.size() << ")";                                                           \
  } while (0)

// Whether two values have the same bits (NaN equal to the same NaN).
template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// Expects two generation reports to agree field by field, bit for bit (the struct's
// padding is not compared: the device leaves it unwritten).
inline void expect_same_stats(const es::GenerationStats& a, const es::GenerationStats& b, const std::string& what) {
  EXPECT_TRUE(same_bits(a.generation, b.generation) && same_bits(a.evaluations, b.evaluations) &&
              same_bits(a.max, b.max) && same_bits(a.min, b.min) && same_bits(a.mean, b.mean) &&
              same_bits(a.std, b.std) && same_bits(a.finite, b.finite) && same_bits(a.best_entry, b.best_entry) &&
              same_bits(a.best_ever, b.best_ever) && same_bits(a.center_fitness, b.center_fitness) &&
              same_bits(a.best_ever_generation, b.best_ever_generation))
      << what << ": stats differ (generation " << a.generation << " vs " << b.generation << ", max " << a.max << " vs "
      << b.max << ", mean " << a.mean << " vs " << b.mean << ", std " << a.std << " vs " << b.std << ")";
}

// Expects every field of two snapshots to have the same bits.
inline void expect_same_snapshot(const es::Snapshot& a, const es::Snapshot& b, const std::string& what) {
  EXPECT_EQ(a.strategy, b.strategy) << what;
  EXPECT_EQ(a.generation, b.generation) << what;
  EVO_EXPECT_SAME_BITS(parent_slot);
  EVO_EXPECT_SAME_BITS(parent_fitness);
  EVO_EXPECT_SAME_BITS(parent_genes);
  EVO_EXPECT_SAME_BITS(plan_a);
  EVO_EXPECT_SAME_BITS(plan_b);
  EVO_EXPECT_SAME_BITS(plan_cut);
  EVO_EXPECT_SAME_BITS(offspring_slot);
  EVO_EXPECT_SAME_BITS(offspring_fitness);
  EVO_EXPECT_SAME_BITS(offspring_genes);
  EVO_EXPECT_SAME_BITS(champion_genes);
  EVO_EXPECT_SAME_BITS(spare_slot);
  EVO_EXPECT_SAME_BITS(spare_genes);
  EVO_EXPECT_SAME_BITS(center);
  EVO_EXPECT_SAME_BITS(stdev);
  EVO_EXPECT_SAME_BITS(velocity);
  EVO_EXPECT_SAME_BITS(adam_m);
  EVO_EXPECT_SAME_BITS(adam_v);
  EVO_EXPECT_SAME_BITS(task_state);
  EXPECT_EQ(std::memcmp(&a.champion, &b.champion, sizeof a.champion), 0) << what << ": champion differs";
  expect_same_stats(a.stats, b.stats, what);
}

#undef EVO_EXPECT_SAME_BITS

// Expects the engine's champion copy to be its snapshot's champion, bit for bit.
inline void expect_champion_is_snapshots(es::Engine& e, const std::string& what) {
  const auto copy = e.champion();
  const auto s = e.snapshot();
  ASSERT_TRUE(copy && s) << what;
  EXPECT_EQ(std::memcmp(&copy->champion, &s->champion, sizeof s->champion), 0) << what << ": champion differs";
  EXPECT_EQ(first_difference(copy->genes, s->champion_genes), -1) << what << ": champion genes differ";
  EXPECT_EQ(copy->genes.size(), s->champion_genes.size()) << what;
}

// A compiled job, failing the test if the spec is invalid.
inline JobModel compile_or_die(const v1::JobSpec& spec) {
  auto m = compile_job(spec);
  EXPECT_TRUE(m) << m.status().message();
  return *m;
}

// An engine for the spec on the given backend.
inline std::unique_ptr<es::Engine> engine_or_die(v1::JobSpec spec, Backend backend, const es::LaunchShape& shape = {}) {
  spec.set_backend(backend_name(backend));
  auto e = es::make_engine(compile_or_die(spec), shape);
  EXPECT_TRUE(e) << e.status().message();
  return e ? std::move(*e) : nullptr;
}

// `s` after a trip through the checkpoint file `path` (written, then read back).
inline es::Snapshot through_checkpoint(const es::Snapshot& s, const std::string& path) {
  const Status written = es::write_checkpoint(path, s);
  EXPECT_TRUE(written.is_ok()) << written.message();
  auto back = es::read_checkpoint(path);
  EXPECT_TRUE(back) << back.status().message();
  return back ? std::move(*back) : es::Snapshot{};
}

}  // namespace evo::testing
