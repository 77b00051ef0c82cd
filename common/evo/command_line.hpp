// How every evo program reads its command line: --help and --version print and exit 0, and any other error
// prints CLI11's message with its usage hint and exits kExitUsage, the usage error of every evo binary.
//
//   if (auto rc = evo::parse_command_line(app, argc, argv)) return *rc;
#pragma once

#include <CLI/CLI.hpp>

#include <optional>

namespace evo {

// The exit code of a bad command line, for every evo binary.
inline constexpr int kExitUsage = 2;

// nullopt: parsed, go on; else the exit code to return now (the message is printed).
inline std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }
  return std::nullopt;
}

}  // namespace evo
