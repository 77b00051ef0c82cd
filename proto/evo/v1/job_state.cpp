#include "evo/v1/job_state.hpp"

#include <algorithm>
#include <cctype>
#include <string_view>

namespace evo::v1 {

std::string state_name(JobState state) {
  constexpr std::string_view kPrefix = "JOB_STATE_";
  const std::string& full = JobState_Name(state);
  if (full.empty()) return "state " + std::to_string(static_cast<int>(state));
  std::string name = full.rfind(kPrefix, 0) == 0 ? full.substr(kPrefix.size()) : full;
  std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
  return name;
}

bool is_final(JobState state) {
  return state == JOB_STATE_SUCCEEDED || state == JOB_STATE_FAILED || state == JOB_STATE_CANCELLED;
}

}  // namespace evo::v1
