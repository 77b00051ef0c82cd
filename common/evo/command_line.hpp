// How every evo program reads its command line: --help and --version print and exit 0, and any other error
// prints a message with its usage hint and exits kExitUsage, the usage error of every evo binary. A flag or
// a subcommand that does not exist is named first, with the nearest one that does ("did you mean").
//
//   if (auto rc = evo::parse_command_line(app, argc, argv)) return *rc;
#pragma once

#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

namespace evo {

// The exit code of a bad command line, for every evo binary.
inline constexpr int kExitUsage = 2;

// nullopt: parsed, go on; else the exit code to return now (the message is printed on stderr).
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv);

// What is wrong with `args` (argv without the program) that CLI11 would report less plainly: the first
// flag that none of the named (sub)commands has, or the first word where a subcommand is required that is
// none of them, with the nearest name that exists; empty when there is no such word.
std::string unknown_word(const CLI::App& app, const std::vector<std::string>& args);

}  // namespace evo
