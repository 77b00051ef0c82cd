#include "evo/spec_flags.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>

#include "evo/atomic_file.hpp"
#include "evo/job_spec.hpp"
#include "evo/robot.hpp"

namespace evo {
namespace {

using google::protobuf::FieldDescriptor;

// What CLI11's help shows as the flag's argument.
std::string argument_name(const SpecField& f) {
  const v1::FieldRule& rule = *f.rule;
  if (rule.choices_size() > 0) {
    std::string names;
    for (const std::string& c : rule.choices()) names += (names.empty() ? "" : ",") + c;
    return "{" + names + "}";
  }
  switch (f.field->cpp_type()) {
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
      return "INT";
    case FieldDescriptor::CPPTYPE_FLOAT:
    case FieldDescriptor::CPPTYPE_DOUBLE:
      return "NUMBER";
    case FieldDescriptor::CPPTYPE_BOOL:
      return "{true,false}";
    default:
      return "TEXT";
  }
}

// The flag's help: what it does, then its default, and its limit unless the argument name lists the choices:
// "ga: mu, parents kept each generation; openai-es, pgpe: samples each generation (even). Default 100; in [2, 16777216]".
std::string help_of(const SpecField& f) {
  std::vector<std::string> details;
  if (!f.rule->default_value().empty()) details.push_back("default " + f.rule->default_value());
  if (f.rule->choices_size() == 0) {
    if (const std::string limit = limit_text(*f.rule); !limit.empty()) details.push_back(limit);
  }
  if (details.empty()) return f.rule->help();
  details.front()[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(details.front()[0])));
  return fmt::format("{}. {}", f.rule->help(), fmt::join(details, "; "));
}

std::string group_of(const SpecField& f) {
  return f.parents.empty() ? "Job spec" : "Job spec: " + f.parents.front()->name();
}

}  // namespace

void SpecFlags::add_to(CLI::App& app) {
  for (const SpecField& f : spec_fields()) {
    if (f.rule->flag().empty()) continue;
    app.add_option_function<std::string>(
           "--" + f.rule->flag(), [this, &f](const std::string& text) { given_.emplace_back(&f, text); }, help_of(f))
        ->type_name(argument_name(f))
        ->group(group_of(f));
  }
  app.add_option_function<std::string>(
         "--robot", [this](const std::string& text) { robot_ = text; },
         "a built-in robot (" + builtin_robot_names() +
             "), or a robot file (a path, or a name ending in .robot) "
             "whose text is sent")
      ->type_name("ROBOT")
      ->group("Job spec: walk");
  app.add_option("--label", labels_, "key=value tag (repeatable)")->type_name("KEY=VALUE")->group("Job spec");
}

Status SpecFlags::apply(v1::JobSpec& spec, std::string_view origin) const {
  v1::JobSpec edited = spec;
  for (const auto& [field, text] : given_) {
    EVO_RETURN_IF_ERROR(set_from_text(edited, *field, text, "--" + field->rule->flag()));
  }
  // the flags the job would not read: their own fields, and the robot's before its file is read
  for (const auto& [field, text] : given_) {
    if (const auto unread = unread_field(edited, field->path)) {
      return invalid_argument(fmt::format("--{} sets {}, which {}", field->rule->flag(), field->path, unread->reason));
    }
  }
  if (robot_) {
    const char* field = is_robot_path(*robot_) ? "walk.robot_file" : "walk.robot";
    if (const auto unread = unread_field(edited, field)) {
      return invalid_argument(fmt::format("--robot sets {}, which {}", field, unread->reason));
    }
    EVO_RETURN_IF_ERROR(set_robot(*robot_, {}, edited.mutable_walk()));
  }
  // the fields of `origin` that the job would not read, because a flag changed its task or strategy, or not
  for (const SpecField& f : spec_fields()) {
    if (!is_set(edited, f)) continue;
    const auto unread = unread_field(edited, f.path);
    if (!unread) continue;
    const std::string what = fmt::format("{} = {} {}", f.path, value_text(edited, f), unread->reason);
    const SpecField& selector = *find_spec_field(unread->selector);
    const auto by_flag =
        std::find_if(given_.rbegin(), given_.rend(), [&](const auto& g) { return g.first == &selector; });
    if (by_flag == given_.rend()) return invalid_argument(fmt::format("{}: {}", origin, what));
    return invalid_argument(
        fmt::format("--{} {} does not fit {}, whose {}", selector.rule->flag(), by_flag->second, origin, what));
  }
  for (const std::string& text : labels_) {
    auto label = parse_label(text);
    if (!label) return label.status();
    (*edited.mutable_labels())[label->first] = label->second;
  }
  spec = std::move(edited);
  return Status::ok();
}

Expected<std::pair<std::string, std::string>> parse_label(std::string_view text) {
  const auto eq = text.find('=');
  if (eq == std::string_view::npos) return invalid_argument(fmt::format("label \"{}\" is not key=value", text));
  if (eq == 0) return invalid_argument(fmt::format("label \"{}\" has an empty key; labels are key=value", text));
  return std::pair{std::string(text.substr(0, eq)), std::string(text.substr(eq + 1))};
}

Status set_robot(const std::string& robot, const std::filesystem::path& base_dir, v1::WalkSpec* walk) {
  if (!is_robot_path(robot)) {
    walk->set_robot(robot);
    return Status::ok();
  }
  std::filesystem::path file(robot);
  if (file.is_relative() && !base_dir.empty()) file = base_dir / file;
  auto text = read_file(file.string(), kMaxRobotFileBytes);
  if (!text) return Status(text.status().code(), "robot file: " + text.status().message());
  if (auto robot = parse_robot(*text, file.string()); !robot) return robot.status();
  walk->set_robot_file(std::move(*text));
  return Status::ok();
}

}  // namespace evo
