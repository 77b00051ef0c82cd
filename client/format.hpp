// Human-readable text of evod's messages (evoctl's output), and the CSV of generation reports.
//
// Functions that show ages take `now` (seconds since the Unix epoch) so that their output is a pure
// function of their arguments.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "evo/progress.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"

namespace evo::client {

// A fitness with 6 significant digits; "-" when NaN (no finite fitness yet).
std::string format_fitness(double fitness);

// A duration, two units at most: "42s", "3m04s", "2h05m", "3d04h"; "-" when negative or not finite.
std::string format_duration(double seconds);

// A byte count in binary units: "512 B", "1.5 KiB", "12.0 MiB", "79.6 GiB".
std::string format_bytes(std::uint64_t bytes);

// Whether a timestamp is set (not the zero time).
bool is_set(const google::protobuf::Timestamp& t);

// Seconds since the Unix epoch.
double epoch_seconds(const google::protobuf::Timestamp& t);

// A timestamp as local time with its age: "2025-05-01 12:30:05 (3m04s ago)"; "-" when unset.
std::string format_time(const google::protobuf::Timestamp& t, double now);

// One phrase about a spec, with unset fields at their defaults:
// "walk, humanoid, 16 hidden, 30 x 20 generations" or "sphere, 30 genes, 100+200 x 300 generations".
// `generations` is the job's budget in generations (Job.generations_budget); <= 0: from the spec.
std::string spec_summary(const v1::JobSpec& spec, std::int64_t generations);

// The job spec's fields with their flags, defaults, limits and help (`evoctl fields`): aligned columns, or a
// Markdown table (docs/JOB_SPEC.md is that table).
std::string spec_fields_text(bool markdown);

// What `evoctl submit` prints: "submitted job-000001 (walk, humanoid, 16 hidden, 30 x 20 generations)".
std::string submitted_text(const v1::Job& job);

// A job's record, one "key: value" line per item (`evoctl status`).
std::string format_job(const v1::Job& job, double now);

// Jobs as an aligned table with the columns ID, NAME, TASK, ROBOT, STATE (", archived" when it is), GEN/BUDGET,
// BEST, BACKEND, AGE/RUNTIME, LABELS (k=v,k=v sorted by key, cut to kLabelsColumnWidth with "...").
std::string jobs_table(const google::protobuf::RepeatedPtrField<v1::Job>& jobs, double now);
inline constexpr std::size_t kLabelsColumnWidth = 40;

// The orders of `evoctl list --sort`, each with the rows it puts first: kCreated the oldest (submission
// order), kFitness the best, kRuntime the longest running, kGeneration the furthest.
enum class JobOrder { kCreated, kFitness, kRuntime, kGeneration };

// An order by its name: "created", "fitness", "runtime" or "generation"; another is an error naming it and them.
Expected<JobOrder> parse_job_order(std::string_view name);

// Sorts jobs by `order`, backwards when `reverse`; ties keep their order, and by fitness the jobs without a
// finite fitness come last either way.
void sort_jobs(JobOrder order, bool reverse, google::protobuf::RepeatedPtrField<v1::Job>* jobs);

// What a server is and holds, one "key: value" line per item (`evoctl info`).
std::string format_server_info(const v1::ServerInfo& info, const std::string& address, double now);

// One job's stored generation reports, as GetHistory returns them.
struct JobHistory {
  std::string id;
  v1::GetHistoryResponse history;
};

// `evoctl history`: the aligned table (history_table_header/_row) or the CSV (history_csv_header/_row) of one
// job or several: one header, then each job's rows in turn. With several jobs each row starts with its job's id,
// in a first column `job`, as grep names the file of each line when it searches several.
std::string history_text(const std::vector<JobHistory>& jobs, bool csv);

// The aligned history table: a header, and one row per report (no trailing newlines).
std::string history_table_header();
std::string history_table_row(const v1::GenerationReport& report);

// The history CSV: a header of GenerationReport's field names, in field order, and one row per report with
// every field; floating-point values with the fewest digits that read back the same bits.
std::string history_csv_header();
std::string history_csv_row(const v1::GenerationReport& report);

// A job as `evoctl compare` shows it: its record and the report of its last generation, if it has run one.
struct JobResult {
  v1::Job job;
  std::optional<v1::GenerationReport> last_report;
};

// `evoctl compare`: a table of the spec fields in which the jobs differ (one row per field, one column per job;
// "-" where a job leaves the field unset, a robot file by its size and SHA-256), then their results side by side:
// state, generation, best fitness, the generation that bred it, evaluations, running time, and where a job runs
// robots the falls of its last generation.
std::string compare_text(const std::vector<JobResult>& jobs);

// The line `evoctl watch` prints when a job's state is new to it: "job-000001 running", "job-000001
// resumed" (running again after a pause), "job-000001 queued: waiting for a run slot"; empty when the
// state is the one seen before.
std::string state_change_text(const v1::Job& job, std::optional<v1::JobState> previous);

// What `evoctl label` prints: "job-000001 labels: team=legs, trial=3", or "job-000001 has no labels".
std::string labels_text(const v1::Job& job);

// What `evoctl champion` prints about a downloaded file.
std::string champion_text(const std::string& id, const v1::ChampionHeader& header, const std::string& path);

}  // namespace evo::client
