// A one-line progress display for a running job: bar toward the budget, fitness, rate, ETA.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

#include "es/population.hpp"

namespace evo {

// Prints generation reports to a stream: redrawn in place on a terminal, one line per
// `every` generations otherwise (logs, CI).
class ProgressLine {
 public:
  ProgressLine(std::FILE* out, std::int64_t budget, int every);

  // Shows the report of a finished generation.
  void update(const es::GenerationStats& s);
  // Ends the display with the final report on its own line.
  void finish(const es::GenerationStats& s);

  // The text of one report (also used by tests).
  static std::string format(const es::GenerationStats& s, std::int64_t budget, double generations_per_second);

 private:
  std::FILE* out_;
  std::int64_t budget_;
  int every_;
  bool terminal_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace evo
