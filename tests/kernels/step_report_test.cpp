// The report a CUDA step leaves for the host (replace.hpp's StepReport): the host must take a
// whole report of its own step and nothing else, whatever order the words arrived in.
#include <gtest/gtest.h>

#include <cstring>

#include "es/replace.hpp"
#include "snapshot_compare.hpp"

namespace evo::es {
namespace {

// Statistics whose every field differs from generation to generation.
GenerationStats stats_of(std::int64_t generation) {
  const auto g = static_cast<float>(generation);
  GenerationStats s{};
  s.generation = generation;
  s.evaluations = 100 * (generation + 1);
  s.max = -1.5f - g;
  s.min = -9.0f - g;
  s.mean = -4.25 - g;
  s.std = 0.5 + g;
  s.finite = 100 - static_cast<int>(generation);
  s.best_entry = 3 + static_cast<int>(generation);
  s.best_ever = -1.0f - g;
  s.best_ever_generation = generation;
  return s;
}

TEST(StepReport, AWholeReportGivesBackItsStatistics) {
  const GenerationStats s = stats_of(7);
  const StepReport r = make_report(s, 42);
  ASSERT_TRUE(is_report_of(r, 42));
  evo::testing::expect_same_stats(reported_stats(r), s, "the report's statistics");
  EXPECT_FALSE(is_report_of(r, 43)) << "another step's report";
}

// Each mix of the step before's words and this step's, as the host could catch it while the
// words arrive, fails the check unless it holds this step's report (a word that is the same in
// both, such as padding, leaves the mix the new report).
TEST(StepReport, AReportCaughtHalfWrittenFailsTheCheck) {
  const StepReport before = make_report(stats_of(7), 42);
  const StepReport now = make_report(stats_of(8), 43);
  const auto* b = reinterpret_cast<const std::uint64_t*>(&before);
  const auto* n = reinterpret_cast<const std::uint64_t*>(&now);
  constexpr int kWords = sizeof(StepReport) / sizeof(std::uint64_t);
  static_assert(kWords <= 16, "every mix of the words is tried");
  for (unsigned fresh = 0; fresh < (1u << kWords); ++fresh) {
    StepReport seen;
    auto* s = reinterpret_cast<std::uint64_t*>(&seen);
    for (int i = 0; i < kWords; ++i) s[i] = (fresh >> i) & 1u ? n[i] : b[i];
    const bool is_now = std::memcmp(&seen, &now, sizeof seen) == 0;
    EXPECT_EQ(is_report_of(seen, 43), is_now) << "words of this step: mask " << fresh;
  }
}

}  // namespace
}  // namespace evo::es
