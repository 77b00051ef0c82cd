#include "evo/log.hpp"

#include <spdlog/spdlog.h>

namespace evo {

void log_info(const std::string& line) { spdlog::info("{}", line); }

}  // namespace evo
