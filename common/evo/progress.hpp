// A one-line progress display for a running job: bar toward the budget, fitness, rate, ETA.
//
// The display only shows numbers it is given; callers own the clock (evo-run measures its
// own run, evoctl watch takes the job's running time from the server's reports).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>

#include "evo/v1/evo.pb.h"

namespace evo {

// The numbers of one progress line.
struct Progress {
  std::int64_t generation;        // last finished generation
  std::int64_t budget;            // generations the budget allows
  double best;                    // best fitness ever (NaN before any finite one)
  double current;                 // best finite fitness of this generation's parents
  double mean;                    // mean finite parent fitness
  double std;                     // its population standard deviation
  double generations_per_second;  // <= 0: unknown (no ETA shown)
  std::int64_t falls = 0;         // robot tasks: episodes of the generation that ended by a fall
  std::int64_t episodes = 0;      // and those simulated (0: an analytic task, no falls shown)
};

// The progress after a served generation; the rate is the job's own (generations over its
// running time), so a display that attaches mid-run shows the real rate.
Progress progress_of(const v1::GenerationReport& report, std::int64_t budget);

// Prints progress lines to a stream: redrawn in place on a terminal, one line per
// `every` generations otherwise (logs, CI).
class ProgressLine {
 public:
  ProgressLine(std::FILE* out, int every);

  // Shows the progress after a finished generation.
  void update(const Progress& p);
  // Ends the display with the final progress on its own line (unless that line was printed already).
  void finish(const Progress& p);
  // Prints `text` on a line of its own, above the progress line on a terminal.
  void note(const std::string& text);

  // The text of one progress line, at most `width` characters (the least needed parts go first: std,
  // now, mean, the bar, the rate); a final line has no ETA (also used by tests).
  static std::string format(const Progress& p, std::size_t width = SIZE_MAX, bool final_line = false);

 private:
  void draw(const Progress& p, bool final_line);
  // the terminal's width in columns (SIZE_MAX off a terminal: a log's lines are whole)
  std::size_t width() const;

  std::FILE* out_;
  int every_;
  bool terminal_;
  std::optional<Progress> shown_;  // what the in-place line shows now (terminal only)
  // generation of the last line written out in full
  std::int64_t last_printed_ = std::numeric_limits<std::int64_t>::min();
};

}  // namespace evo
