#include "progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>

namespace evo {

ProgressLine::ProgressLine(std::FILE* out, std::int64_t budget, int every)
    : out_(out),
      budget_(budget),
      every_(std::max(1, every)),
      terminal_(isatty(fileno(out)) != 0),
      start_(std::chrono::steady_clock::now()) {}

std::string ProgressLine::format(const es::GenerationStats& s, std::int64_t budget, double rate) {
  constexpr int kBarWidth = 24;
  const double done = budget > 0 ? std::clamp(static_cast<double>(s.generation) / budget, 0.0, 1.0) : 0.0;
  const int filled = static_cast<int>(done * kBarWidth);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(kBarWidth - filled), '-');
  std::string eta = "--:--";
  if (rate > 0.0) {
    const auto left = static_cast<long long>(std::ceil(static_cast<double>(budget - s.generation) / rate));
    char buf[32];
    std::snprintf(buf, sizeof buf, "%lld:%02lld", left / 60, left % 60);
    eta = buf;
  }
  char line[256];
  std::snprintf(line, sizeof line,
                "gen %6lld/%lld [%s] %3.0f%%  best %-12.6g mean %-12.6g std %-10.4g %7.1f gen/s  ETA %s",
                static_cast<long long>(s.generation), static_cast<long long>(budget), bar.c_str(), 100.0 * done,
                static_cast<double>(s.best_ever), s.mean, s.std, rate, eta.c_str());
  return line;
}

void ProgressLine::update(const es::GenerationStats& s) {
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = seconds > 0.0 ? static_cast<double>(s.generation) / seconds : 0.0;
  if (terminal_) {
    std::fprintf(out_, "\r%s", format(s, budget_, rate).c_str());
  } else if (s.generation % every_ == 0) {
    std::fprintf(out_, "%s\n", format(s, budget_, rate).c_str());
  }
  std::fflush(out_);
}

void ProgressLine::finish(const es::GenerationStats& s) {
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = seconds > 0.0 ? static_cast<double>(s.generation) / seconds : 0.0;
  if (terminal_) {
    std::fprintf(out_, "\r%s\n", format(s, budget_, rate).c_str());
  } else if (s.generation % every_ != 0) {  // not printed by update() yet
    std::fprintf(out_, "%s\n", format(s, budget_, rate).c_str());
  }
  std::fflush(out_);
}

}  // namespace evo
