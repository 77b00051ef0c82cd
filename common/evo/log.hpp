// Logging for code that nvcc compiles: spdlog 1.10 with fmt 9 does not build under nvcc
// in C++20 mode (fmt's consteval format strings), so .cu files log through these, which
// forward to spdlog from a g++-compiled unit.
#pragma once

#include <string>

namespace evo {

// Logs one line at info level.
void log_info(const std::string& line);

}  // namespace evo
