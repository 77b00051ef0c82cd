#include "evo/command_line.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>

namespace evo {
namespace {

// Edits (insertions, deletions, substitutions) between two words.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

// The name in `names` nearest to `word`, if it is near enough to be a typo of it (a third of its letters).
std::string nearest(const std::string& word, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_distance = word.size() / 3 + 1;
  for (const std::string& n : names) {
    const std::size_t d = edit_distance(word, n);
    if (d < best_distance) {
      best_distance = d;
      best = n;
    }
  }
  return best;
}

void add_flags(const CLI::App& app, std::vector<std::string>& flags) {
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& n : o->get_lnames()) flags.push_back("--" + n);
    for (const std::string& n : o->get_snames()) flags.push_back("-" + n);
  }
}

}  // namespace

std::string unknown_word(const CLI::App& app, const std::vector<std::string>& args) {
  const CLI::App* at = &app;
  std::vector<std::string> flags;
  add_flags(app, flags);
  bool subcommand_named = false;
  for (const std::string& arg : args) {
    if (arg == "--") break;
    if (arg.size() > 1 && arg[0] == '-' && std::isdigit(static_cast<unsigned char>(arg[1])) == 0) {
      const std::string flag = arg.substr(0, arg.find('='));
      if (std::find(flags.begin(), flags.end(), flag) != flags.end()) continue;
      const std::string near = nearest(flag, flags);
      return "unknown flag " + flag + (near.empty() ? "" : " (did you mean " + near + "?)");
    }
    // a word: a subcommand of where we are, or an argument
    std::vector<std::string> names;
    for (const CLI::App* sub : at->get_subcommands([](const CLI::App*) { return true; }))
      names.push_back(sub->get_name());
    const auto found = std::find(names.begin(), names.end(), arg);
    if (found != names.end()) {
      at = at->get_subcommand(arg);
      add_flags(*at, flags);
      subcommand_named = true;
      continue;
    }
    if (!subcommand_named && !names.empty() && at->get_require_subcommand_min() > 0) {
      const std::string near = nearest(arg, names);
      return "unknown command " + arg + (near.empty() ? "" : " (did you mean " + near + "?)");
    }
  }
  return "";
}

std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    const std::string unknown = unknown_word(app, std::vector<std::string>(argv + 1, argv + argc));
    if (unknown.empty()) {
      app.exit(e);
    } else {
      const std::string program = std::filesystem::path(argv[0]).filename().string();
      std::fprintf(stderr, "%s: %s\nRun with --help for more information.\n", program.c_str(), unknown.c_str());
    }
    return kExitUsage;
  }
  return std::nullopt;
}

}  // namespace evo
