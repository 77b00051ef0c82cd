// The job-spec flags of `evoctl submit` and `evo-run`, built from the spec's rules (spec_rules.hpp): one flag
// per ruled field that names one, with the field's default and limit in its help, plus --robot (a built-in
// robot, or a robot file that is read here and sent as text) and --label (repeatable key=value).
//
//   CLI::App app;
//   SpecFlags flags;
//   flags.add_to(app);
//   app.parse(argc, argv);
//   EVO_RETURN_IF_ERROR(flags.apply(spec));   // only the flags given change `spec`
#pragma once

#include <CLI/CLI.hpp>

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "evo/spec_rules.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"

namespace evo {

class SpecFlags {
 public:
  SpecFlags() = default;
  // the flags' callbacks hold `this`
  SpecFlags(const SpecFlags&) = delete;
  SpecFlags& operator=(const SpecFlags&) = delete;

  // Adds the flags to `app`, each in the group of its part of the spec.
  void add_to(CLI::App& app);

  // Writes the flags that were given into `spec` (a robot path relative to the working directory), which came
  // from `origin` ("the preset sphere", "job file job.json"; empty: an empty spec). An error names the flag and
  // the value, and leaves `spec` as it was. A field that the job would not read (unread_field, job_spec.hpp) is
  // such an error: a flag's own, or one that `origin` sets and a flag's task or strategy leaves unread.
  Status apply(v1::JobSpec& spec, std::string_view origin = "") const;

 private:
  std::vector<std::pair<const SpecField*, std::string>> given_;  // in the order they were given
  std::optional<std::string> robot_;
  std::vector<std::string> labels_;
};

// Splits "key=value" at its first '='; an empty key or a missing '=' is an error.
Expected<std::pair<std::string, std::string>> parse_label(std::string_view text);

// Sets the walk's robot: a built-in name into walk.robot, or the text of the file that a path
// (is_robot_path) names (a relative one against `base_dir`) into walk.robot_file, once it parses: an error in it
// names the file and the line ("robots/crab.robot:3: ...").
Status set_robot(const std::string& robot, const std::filesystem::path& base_dir, v1::WalkSpec* walk);

}  // namespace evo
