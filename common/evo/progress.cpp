#include "evo/progress.hpp"

#include <fmt/format.h>

#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace evo {

Progress progress_of(const v1::GenerationReport& r, std::int64_t budget) {
  const double rate = r.elapsed_seconds() > 0.0 ? static_cast<double>(r.generation()) / r.elapsed_seconds() : 0.0;
  return {r.generation(), budget, static_cast<double>(r.best_ever()), static_cast<double>(r.max()), r.mean(),
          r.std(),        rate,   r.falls(),                          r.episodes()};
}

ProgressLine::ProgressLine(std::FILE* out, int every)
    : out_(out), every_(std::max(1, every)), terminal_(isatty(fileno(out)) != 0) {}

std::string ProgressLine::format(const Progress& p, std::size_t width, bool final_line) {
  constexpr int kBarWidth = 24;
  const double done =
      p.budget > 0 ? std::clamp(static_cast<double>(p.generation) / static_cast<double>(p.budget), 0.0, 1.0) : 0.0;
  const int filled = static_cast<int>(done * kBarWidth);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(kBarWidth - filled), '-');
  const double rate = p.generations_per_second > 0.0 ? p.generations_per_second : 0.0;
  std::string eta = "--:--";
  if (rate > 0.0) {
    const double left_generations = static_cast<double>(std::max<std::int64_t>(0, p.budget - p.generation));
    const auto left = static_cast<long long>(std::ceil(left_generations / rate));
    eta = fmt::format("{}:{:02}", left / 60, left % 60);
  }
  // the parts in the line's order, each with its rank: the highest ranks go first when the line is too wide
  struct Part {
    std::string text;
    int rank;
  };
  std::vector<Part> parts = {{fmt::format("gen {:6}/{}", p.generation, p.budget), 0},
                             {fmt::format("[{}]", bar), 6},
                             {fmt::format("{:3.0f}% ", 100.0 * done), 0},
                             {fmt::format("best {:<12.6g}", p.best), 0},
                             {fmt::format("now {:<12.6g}", p.current), 8},
                             {fmt::format("mean {:<12.6g}", p.mean), 7},
                             {fmt::format("std {:<10.4g}", p.std), 9}};
  if (p.episodes > 0) parts.push_back({fmt::format("falls {}/{}", p.falls, p.episodes), 1});
  parts.push_back({fmt::format("{:7.1f} gen/s ", rate), 5});
  if (!final_line) parts.push_back({"ETA " + eta, 2});
  const auto joined = [&] {
    std::string line;
    for (const Part& part : parts) line += (line.empty() ? "" : " ") + part.text;
    return line;
  };
  std::string line = joined();
  while (line.size() > width) {
    const auto least = std::max_element(parts.begin(), parts.end(),
                                        [](const Part& a, const Part& b) { return a.rank < b.rank; });
    if (least->rank == 0) return line.substr(0, width);  // only the essentials left: cut
    parts.erase(least);
    line = joined();
  }
  return line;
}

std::size_t ProgressLine::width() const {
  winsize size{};
  if (!terminal_ || ioctl(fileno(out_), TIOCGWINSZ, &size) != 0 || size.ws_col == 0) return SIZE_MAX;
  return size.ws_col - 1u;  // a line as wide as the terminal would wrap the cursor
}

void ProgressLine::draw(const Progress& p, bool final_line) {
  // on a terminal the line is redrawn in place (and cleared to its end, in case it got shorter)
  std::fprintf(out_, "\r%s\033[K%s", format(p, width(), final_line).c_str(), final_line ? "\n" : "");
  shown_ = final_line ? std::nullopt : std::optional<Progress>(p);
  if (final_line) last_printed_ = p.generation;
}

void ProgressLine::update(const Progress& p) {
  if (terminal_) {
    draw(p, false);
  } else if (p.generation % every_ == 0) {
    std::fprintf(out_, "%s\n", format(p).c_str());
    last_printed_ = p.generation;
  }
  std::fflush(out_);
}

void ProgressLine::finish(const Progress& p) {
  if (terminal_) {
    draw(p, true);
  } else if (last_printed_ != p.generation) {  // not printed by update() yet
    std::fprintf(out_, "%s\n", format(p, SIZE_MAX, true).c_str());
    last_printed_ = p.generation;
  }
  std::fflush(out_);
}

void ProgressLine::note(const std::string& text) {
  if (terminal_ && shown_) {
    // replace the in-place line by the note, then draw the progress again below it
    std::fprintf(out_, "\r\033[K%s\n", text.c_str());
    draw(*shown_, false);
  } else {
    std::fprintf(out_, "%s\n", text.c_str());
  }
  std::fflush(out_);
}

}  // namespace evo
