#include "format.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <google/protobuf/descriptor.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <ctime>
#include <functional>
#include <vector>

#include "evo/job_spec.hpp"
#include "evo/sha256.hpp"
#include "evo/spec_rules.hpp"
#include "evo_client.hpp"

namespace evo::client {
namespace {

// rows of cells as columns padded to their widest cell, two spaces apart; control characters in a
// cell (a stored name or label from before they were refused) are escaped, so that they can neither
// end the output at a NUL nor act on the terminal
std::string table(std::vector<std::vector<std::string>> rows) {
  for (auto& row : rows) {
    for (auto& cell : row) cell = escape_control_characters(cell);
  }
  std::vector<std::size_t> widths;
  for (const auto& row : rows) {
    widths.resize(std::max(widths.size(), row.size()), 0);
    for (std::size_t c = 0; c < row.size(); ++c) widths[c] = std::max(widths[c], row[c].size());
  }
  std::string out;
  for (const auto& row : rows) {
    std::string line;
    for (std::size_t c = 0; c < row.size(); ++c) {
      line += row[c];
      if (c + 1 < row.size()) line.append(widths[c] - row[c].size() + 2, ' ');
    }
    out += line + "\n";
  }
  return out;
}

// "key: value" lines with the values aligned
class KeyValues {
 public:
  void add(std::string key, std::string_view value) {
    keys_.push_back(std::move(key));
    values_.push_back(escape_control_characters(value));
  }
  std::string str() const {
    std::size_t width = 0;
    for (const auto& key : keys_) width = std::max(width, key.size());
    std::string out;
    for (std::size_t i = 0; i < keys_.size(); ++i)
      out += keys_[i] + ":" + std::string(width - keys_[i].size() + 1, ' ') + values_[i] + "\n";
    return out;
  }

 private:
  std::vector<std::string> keys_;
  std::vector<std::string> values_;
};

// a spec with its unset fields at their defaults (evod stores specs so, but a spec read here may not be)
v1::JobSpec with_defaults(v1::JobSpec spec) {
  fill_spec_defaults(spec);
  return spec;
}

// the labels as key=value, sorted by key (map order is unspecified), joined by `separator`, control characters escaped
std::string joined_labels(const v1::JobSpec& spec, std::string_view separator) {
  std::vector<std::string> labels;
  for (const auto& [k, v] : spec.labels()) labels.push_back(escape_control_characters(k + "=" + v));
  std::sort(labels.begin(), labels.end());
  std::string joined;
  for (const auto& l : labels) joined += (joined.empty() ? "" : std::string(separator)) + l;
  return joined;
}

constexpr std::pair<const char*, JobOrder> kJobOrders[] = {
    {"created", JobOrder::kCreated},
    {"fitness", JobOrder::kFitness},
    {"runtime", JobOrder::kRuntime},
    {"generation", JobOrder::kGeneration},
};

std::string gen_budget(const v1::Job& job) {
  const std::string done = job.generation() < 0 ? "-" : std::to_string(job.generation());
  return done + "/" + std::to_string(job.generations_budget());
}

// a robot task's episodes that ended by a fall, of those simulated in the report's generation: "7/129"; "-" for
// the analytic tasks, which simulate none
std::string falls_text(const v1::GenerationReport& r) {
  return r.episodes() > 0 ? fmt::format("{}/{}", r.falls(), r.episodes()) : "-";
}

// a spec field's value in a table: "-" when unset, a robot file by its size and the start of its SHA-256
std::string field_cell(const v1::JobSpec& spec, const SpecField& f) {
  if (!is_set(spec, f)) return "-";
  if (f.path == "walk.robot_file") {
    const std::string& text = spec.walk().robot_file();
    return fmt::format("file, {}, sha256 {}", format_bytes(text.size()), sha256_hex(text).substr(0, 12));
  }
  return value_text(spec, f);
}

}  // namespace

std::string format_fitness(double fitness) {
  if (std::isnan(fitness)) return "-";
  return fmt::format("{:.6g}", fitness);
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) return "-";
  if (seconds < 10.0) return fmt::format("{:.1f}s", seconds);
  const auto s = static_cast<long long>(seconds);
  if (s < 60) return fmt::format("{}s", s);
  if (s < 3600) return fmt::format("{}m{:02}s", s / 60, s % 60);
  if (s < 86400) return fmt::format("{}h{:02}m", s / 3600, (s % 3600) / 60);
  return fmt::format("{}d{:02}h", s / 86400, (s % 86400) / 3600);
}

std::string format_bytes(std::uint64_t bytes) {
  static constexpr const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB", "PiB"};
  if (bytes < 1024) return std::to_string(bytes) + " B";
  double value = static_cast<double>(bytes) / 1024.0;
  int unit = 0;
  while (value >= 1024.0 && unit + 1 < static_cast<int>(std::size(kUnits))) {
    value /= 1024.0;
    ++unit;
  }
  return fmt::format("{:.1f} {}", value, kUnits[unit]);
}

bool is_set(const google::protobuf::Timestamp& t) { return t.seconds() != 0 || t.nanos() != 0; }

double epoch_seconds(const google::protobuf::Timestamp& t) {
  return static_cast<double>(t.seconds()) + 1e-9 * static_cast<double>(t.nanos());
}

std::string format_time(const google::protobuf::Timestamp& t, double now) {
  if (!is_set(t)) return "-";
  const std::time_t seconds = static_cast<std::time_t>(t.seconds());
  std::tm local{};
  localtime_r(&seconds, &local);
  char buf[64];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &local);
  return std::string(buf) + " (" + format_duration(now - epoch_seconds(t)) + " ago)";
}

std::string spec_summary(const v1::JobSpec& submitted, std::int64_t generations) {
  const v1::JobSpec spec = with_defaults(submitted);
  const std::int64_t budget = generations > 0 ? generations : spec.budget().generations();
  const int mu = spec.es().population();
  const int lambda = spec.es().offspring() != 0 ? spec.es().offspring() : mu;
  std::string text = spec.task();
  if (text == "walk" || text == "goal") {
    if (spec.walk().has_robot_file())
      text += ", robot file (" + format_bytes(spec.walk().robot_file().size()) + ")";
    else
      text += ", " + spec.walk().robot();
    text += ", " + std::to_string(spec.walk().hidden()) + " hidden";
  } else {
    text += ", " + std::to_string(spec.dimensions()) + " genes";
  }
  text += ", " + std::to_string(mu);
  if (lambda != mu) text += "+" + std::to_string(lambda);
  return text + " x " + std::to_string(budget) + " generations";
}

std::string spec_fields_text(bool markdown) {
  std::vector<std::vector<std::string>> rows;
  rows.push_back({"FIELD", "FLAG", "DEFAULT", "LIMIT", "WHAT"});
  for (const SpecField& f : spec_fields()) {
    const v1::FieldRule& rule = *f.rule;
    rows.push_back({f.path, rule.flag().empty() ? "-" : "--" + rule.flag(),
                    rule.default_value().empty() ? "-" : rule.default_value(),
                    limit_text(rule).empty() ? "-" : limit_text(rule), rule.help()});
  }
  if (!markdown) return table(rows);
  std::string out;
  for (std::size_t r = 0; r < rows.size(); ++r) {
    std::string line = "|";
    for (std::size_t c = 0; c < rows[r].size(); ++c) {
      // code spans for the names, which hold underscores and dashes
      const bool code = r > 0 && c < 2 && rows[r][c] != "-";
      line += code ? fmt::format(" `{}` |", rows[r][c]) : fmt::format(" {} |", rows[r][c]);
    }
    out += line + "\n";
    if (r == 0) out += "| --- | --- | --- | --- | --- |\n";
  }
  return out;
}

std::string submitted_text(const v1::Job& job) {
  std::string text = "submitted " + job.id() + " (" + spec_summary(job.spec(), job.generations_budget()) + ")";
  if (job.state() != v1::JOB_STATE_QUEUED && job.state() != v1::JOB_STATE_UNSPECIFIED)
    text += ", " + state_name(job.state());
  return text;
}

std::string format_job(const v1::Job& job, double now) {
  KeyValues items;
  items.add("id", job.id());
  if (!job.spec().name().empty()) items.add("name", job.spec().name());
  if (!job.spec().labels().empty()) items.add("labels", joined_labels(job.spec(), ", "));
  items.add("state", state_name(job.state()) + (job.message().empty() ? "" : ": " + job.message()));
  if (job.archived()) items.add("archived", "yes (`evoctl list` shows it with --archived)");
  std::string generation = gen_budget(job);
  if (job.generations_budget() > 0 && job.generation() >= 0)
    generation += fmt::format(
        " ({:.0f}%)", 100.0 * static_cast<double>(job.generation()) / static_cast<double>(job.generations_budget()));
  items.add("generation", generation);
  items.add("best fitness", std::isnan(job.best_fitness())
                                ? std::string("- (no finite fitness yet)")
                                : format_fitness(job.best_fitness()) + " (bred in generation " +
                                      std::to_string(job.best_generation()) + ")");
  items.add("evaluations", std::to_string(job.evaluations()));
  items.add("genome", std::to_string(job.genome_length()) + " genes");
  items.add("backend", job.backend().empty() ? std::string("- (not started)")
                                             : job.backend() + (job.device().empty() ? "" : " (" + job.device() + ")"));
  if (!job.controllers().empty()) items.add("controllers", job.controllers());
  items.add("state bytes", format_bytes(job.state_bytes()));
  items.add("created", format_time(job.created_at(), now));
  items.add("started", format_time(job.started_at(), now));
  items.add("finished", format_time(job.finished_at(), now));
  items.add("running time", format_duration(job.running_seconds()));
  items.add("checkpoint", job.checkpoint_generation() < 0
                              ? std::string("none yet")
                              : "generation " + std::to_string(job.checkpoint_generation()));
  items.add("spec", spec_summary(job.spec(), job.generations_budget()));
  const v1::JobSpec spec = with_defaults(job.spec());
  items.add("seed", std::to_string(spec.seed()));
  items.add("requested backend", spec.backend());
  return items.str();
}

std::string jobs_table(const google::protobuf::RepeatedPtrField<v1::Job>& jobs, double now) {
  std::vector<std::vector<std::string>> rows;
  rows.push_back({"ID", "NAME", "TASK", "ROBOT", "STATE", "GEN/BUDGET", "BEST", "BACKEND", "AGE/RUNTIME", "LABELS"});
  for (const auto& job : jobs) {
    const std::string age = is_set(job.created_at()) ? format_duration(now - epoch_seconds(job.created_at())) : "-";
    const std::string runtime = is_set(job.started_at()) ? format_duration(job.running_seconds()) : "-";
    std::string labels = job.spec().labels().empty() ? "-" : joined_labels(job.spec(), ",");
    if (labels.size() > kLabelsColumnWidth) labels = labels.substr(0, kLabelsColumnWidth - 3) + "...";
    rows.push_back({job.id(), job.spec().name().empty() ? "-" : job.spec().name(), with_defaults(job.spec()).task(),
                    job.robot().empty() ? "-" : job.robot(),
                    state_name(job.state()) + (job.archived() ? ", archived" : ""), gen_budget(job),
                    format_fitness(job.best_fitness()), job.backend().empty() ? "-" : job.backend(),
                    age + "/" + runtime, labels});
  }
  return table(rows);
}

Expected<JobOrder> parse_job_order(std::string_view name) {
  if (const std::optional<JobOrder> order = from_name(name, kJobOrders)) return *order;
  std::string names;
  for (const auto& [n, order] : kJobOrders) names += (names.empty() ? "" : ", ") + std::string(n);
  return invalid_argument(fmt::format("--sort = \"{}\" is not an order: must be one of {}", name, names));
}

void sort_jobs(JobOrder order, bool reverse, google::protobuf::RepeatedPtrField<v1::Job>* jobs) {
  // whether a's row comes before b's in the order's own direction: the oldest first (ids count
  // submissions: job-000999 before job-1000000), the best, the longest running, the furthest
  const auto before = [order](const v1::Job& a, const v1::Job& b) {
    switch (order) {
      case JobOrder::kCreated:
        return a.id().size() != b.id().size() ? a.id().size() < b.id().size() : a.id() < b.id();
      case JobOrder::kFitness:
        return a.best_fitness() > b.best_fitness();
      case JobOrder::kRuntime:
        return a.running_seconds() > b.running_seconds();
      case JobOrder::kGeneration:
        return a.generation() > b.generation();
    }
    return false;
  };
  std::stable_sort(jobs->begin(), jobs->end(), [&](const v1::Job& a, const v1::Job& b) {
    if (order == JobOrder::kFitness && (std::isnan(a.best_fitness()) || std::isnan(b.best_fitness())))
      return !std::isnan(a.best_fitness());  // no fitness: last
    return reverse ? before(b, a) : before(a, b);
  });
}

std::string format_server_info(const v1::ServerInfo& info, const std::string& address, double now) {
  KeyValues items;
  items.add("server", address);
  items.add("version", info.version());
  items.add("backends", info.backends() + " (a job with backend auto gets " + info.default_backend() + ")");
  if (info.device_name().empty()) {
    items.add("device", "none (no usable GPU)");
  } else {
    items.add("device", info.device_name());
    items.add("device memory", format_bytes(info.device_memory_total()) + " total, " +
                                   format_bytes(info.device_memory_free()) + " free, " +
                                   format_bytes(info.device_memory_reserved()) + " reserved by running jobs");
  }
  items.add("worker threads", std::to_string(info.worker_threads()));
  items.add("jobs", std::to_string(info.jobs_running()) + " running (at most " +
                        std::to_string(info.max_running_jobs()) + " at once), " + std::to_string(info.jobs_queued()) +
                        " queued, " + std::to_string(info.jobs_paused()) + " paused, " +
                        std::to_string(info.jobs_total()) + " in all");
  items.add("started", format_time(info.started_at(), now));
  items.add("uptime", is_set(info.started_at()) ? format_duration(now - epoch_seconds(info.started_at())) : "-");
  return items.str();
}

std::string history_table_header() {
  return fmt::format("{:>10} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>7} {:>9} {:>9} {:>9} {:>11}", "generation",
                     "evaluations", "best_ever", "max", "mean", "std", "min", "finite", "elapsed", "es s", "eval s",
                     "falls");
}

std::string history_table_row(const v1::GenerationReport& r) {
  return fmt::format("{:10} {:12} {:12.6g} {:12.6g} {:12.6g} {:12.6g} {:12.6g} {:7} {:9.2f} {:9.4g} {:9.4g} {:>11}",
                     r.generation(), r.evaluations(), r.best_ever(), r.max(), r.mean(), r.std(), r.min(), r.finite(),
                     r.elapsed_seconds(), r.es_seconds(), r.evaluation_seconds(), falls_text(r));
}

std::string history_text(const std::vector<JobHistory>& jobs, bool csv) {
  std::size_t id_width = std::string_view("job").size();
  for (const JobHistory& j : jobs) id_width = std::max(id_width, j.id.size());
  // the cell of the job column before a row, where there is one
  const auto job_cell = [&](std::string_view id) {
    if (jobs.size() < 2) return std::string();
    return csv ? fmt::format("{},", id) : fmt::format("{:<{}} ", id, id_width);
  };
  std::string out = job_cell("job") + (csv ? history_csv_header() : history_table_header()) + "\n";
  for (const JobHistory& j : jobs) {
    for (const v1::GenerationReport& r : j.history.reports())
      out += job_cell(j.id) + (csv ? history_csv_row(r) : history_table_row(r)) + "\n";
  }
  return out;
}

std::string history_csv_header() {
  const auto* d = v1::GenerationReport::descriptor();
  std::string line;
  for (int i = 0; i < d->field_count(); ++i) line += (i > 0 ? "," : "") + d->field(i)->name();
  return line;
}

std::string history_csv_row(const v1::GenerationReport& report) {
  using google::protobuf::FieldDescriptor;
  const auto* d = v1::GenerationReport::descriptor();
  const auto* reflection = v1::GenerationReport::GetReflection();
  std::string line;
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (i > 0) line += ",";
    switch (f->cpp_type()) {
      case FieldDescriptor::CPPTYPE_INT32:
        line += std::to_string(reflection->GetInt32(report, f));
        break;
      case FieldDescriptor::CPPTYPE_INT64:
        line += std::to_string(reflection->GetInt64(report, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT32:
        line += std::to_string(reflection->GetUInt32(report, f));
        break;
      case FieldDescriptor::CPPTYPE_UINT64:
        line += std::to_string(reflection->GetUInt64(report, f));
        break;
      case FieldDescriptor::CPPTYPE_FLOAT:
        line += fmt::format("{}", reflection->GetFloat(report, f));
        break;
      case FieldDescriptor::CPPTYPE_DOUBLE:
        line += fmt::format("{}", reflection->GetDouble(report, f));
        break;
      case FieldDescriptor::CPPTYPE_BOOL:
        line += reflection->GetBool(report, f) ? "true" : "false";
        break;
      default:
        break;  // GenerationReport has only numbers; a later non-numeric field shows empty
    }
  }
  return line;
}

std::string compare_text(const std::vector<JobResult>& jobs) {
  std::vector<std::string> ids;
  for (const JobResult& j : jobs) ids.push_back(j.job.id());
  // a row per item: its name, then one cell per job
  const auto row = [&](std::string name, const auto& cell) {
    std::vector<std::string> cells{std::move(name)};
    for (const JobResult& j : jobs) cells.push_back(cell(j));
    return cells;
  };
  const auto differs = [](const std::vector<std::string>& cells) {
    return std::adjacent_find(cells.begin() + 1, cells.end(), std::not_equal_to<>()) != cells.end();
  };

  std::vector<std::vector<std::string>> fields{row("FIELD", [](const JobResult& j) { return j.job.id(); })};
  for (const SpecField& f : spec_fields()) {
    auto cells = row(f.path, [&](const JobResult& j) { return field_cell(j.job.spec(), f); });
    if (differs(cells)) fields.push_back(std::move(cells));
  }
  auto labels = row("labels", [](const JobResult& j) {
    const std::string text = joined_labels(j.job.spec(), ", ");
    return text.empty() ? std::string("-") : text;
  });
  if (differs(labels)) fields.push_back(std::move(labels));

  std::vector<std::vector<std::string>> results{
      row("RESULT", [](const JobResult& j) { return j.job.id(); }),
      row("state", [](const JobResult& j) { return state_name(j.job.state()); }),
      row("generation", [](const JobResult& j) { return gen_budget(j.job); }),
      row("best fitness", [](const JobResult& j) { return format_fitness(j.job.best_fitness()); }),
      row("best generation",
          [](const JobResult& j) {
            return std::isnan(j.job.best_fitness()) ? std::string("-") : std::to_string(j.job.best_generation());
          }),
      row("evaluations", [](const JobResult& j) { return std::to_string(j.job.evaluations()); }),
      row("running time", [](const JobResult& j) { return format_duration(j.job.running_seconds()); })};
  const auto falls = row("falls (last generation)",
                         [](const JobResult& j) { return j.last_report ? falls_text(*j.last_report) : "-"; });
  if (std::any_of(falls.begin() + 1, falls.end(), [](const std::string& c) { return c != "-"; }))
    results.push_back(falls);

  const std::string differences = fields.size() > 1 ? table(fields) : "no field of the specs differs\n";
  return differences + "\n" + table(results);
}

std::string state_change_text(const v1::Job& job, std::optional<v1::JobState> previous) {
  if (previous && *previous == job.state()) return "";
  std::string word = state_name(job.state());
  if (previous && *previous == v1::JOB_STATE_PAUSED &&
      (job.state() == v1::JOB_STATE_RUNNING || job.state() == v1::JOB_STATE_QUEUED))
    word = job.state() == v1::JOB_STATE_RUNNING ? "resumed" : "resumed, queued";
  return job.id() + " " + word + (job.message().empty() ? "" : ": " + escape_control_characters(job.message()));
}

std::string labels_text(const v1::Job& job) {
  if (job.spec().labels().empty()) return job.id() + " has no labels";
  return job.id() + " labels: " + joined_labels(job.spec(), ", ");
}

std::string champion_text(const std::string& id, const v1::ChampionHeader& h, const std::string& path) {
  return "champion of " + id + " as of generation " + std::to_string(h.as_of_generation()) + ": fitness " +
         format_fitness(h.fitness()) + " (bred in generation " + std::to_string(h.bred_generation()) + "), " +
         std::to_string(h.total_bytes()) + " bytes, sha256 " + h.sha256().substr(0, 12) + "…, written to " + path;
}

}  // namespace evo::client
