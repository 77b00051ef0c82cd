// Bit-for-bit comparison of two engine snapshots.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "es/engine.hpp"
#include "evo/job_spec.hpp"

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

#define EVO_EXPECT_SAME_BITS(field)                                                              \
  do {                                                                                           \
    const long at = first_difference(a.field, b.field);                                          \
    EXPECT_EQ(at, -1) << what << ": " #field " differs at " << at << " (sizes " << a.field.size() \
                      << ", " << b.field.size() << ")";                                          \
  } while (0)

// Expects every field of two snapshots to have the same bits.
inline void expect_same_snapshot(const es::Snapshot& a, const es::Snapshot& b, const std::string& what) {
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
  EXPECT_EQ(std::memcmp(&a.champion, &b.champion, sizeof a.champion), 0) << what << ": champion differs";
  EXPECT_EQ(std::memcmp(&a.stats, &b.stats, sizeof a.stats), 0)
      << what << ": stats differ (max " << a.stats.max << " vs " << b.stats.max << ", mean " << a.stats.mean << " vs "
      << b.stats.mean << ")";
}

#undef EVO_EXPECT_SAME_BITS

// A compiled job, failing the test if the spec is invalid.
inline JobModel compile_or_die(const JobSpec& spec) {
  auto m = compile_job(spec);
  EXPECT_TRUE(m) << m.status().message();
  return *m;
}

// An engine for the spec on the given backend.
inline std::unique_ptr<es::Engine> engine_or_die(JobSpec spec, Backend backend, const es::LaunchShape& shape = {}) {
  spec.backend = backend;
  auto e = es::make_engine(compile_or_die(spec), shape);
  EXPECT_TRUE(e) << e.status().message();
  return e ? std::move(*e) : nullptr;
}

}  // namespace evo::testing
