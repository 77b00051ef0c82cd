// evoctl: the command-line client of evod.
//
//   evoctl submit --preset humanoid-walk --watch
//   evoctl submit job.json --generations 500 --label team=walkers
//   evoctl list --state running
//   evoctl watch job-000001
//   evoctl champion job-000001 -o walker.json && evoctl replay walker.json
//
// Exit codes (docs/EVOCTL.md): 0 ok, 1 error, 2 usage or INVALID_ARGUMENT, 3 NOT_FOUND,
// 4 FAILED_PRECONDITION, 5 server unreachable, 6 RESOURCE_EXHAUSTED, 7 watched job cancelled.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dashboard/page.hpp"
#include "dashboard/server.hpp"
#include "evo/atomic_file.hpp"
#include "evo/champion.hpp"
#include "evo/command_line.hpp"
#include "evo/progress.hpp"
#include "evo_client.hpp"
#include "format.hpp"
#include "sim/replay.hpp"

namespace {

using evo::client::Client;
namespace v1 = evo::v1;

// options every subcommand takes
struct Common {
  std::string server;
  bool json = false;
};

// A client of the server that --server, $EVO_SERVER or the default names.
Client connect_to(const Common& common) { return evo::client::connect(evo::client::server_address(common.server)); }

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

void print_json(const google::protobuf::Message& m) {
  std::printf("%s\n", evo::client::to_json(m).c_str());
  std::fflush(stdout);
}

int fail(const grpc::Status& s, const Client& client, const std::string& hint = "") {
  std::fprintf(stderr, "%s\n", evo::client::error_text(s, client.address(), hint).c_str());
  return evo::client::exit_code(s);
}

int fail(const evo::Status& s) {
  std::fprintf(stderr, "%s\n", evo::client::error_text(s).c_str());
  return evo::client::exit_code(s);
}

// a generation number's check, which --help leaves out (CLI11 would show "INT:NONNEGATIVE"): no generation is
// negative
const CLI::Validator kGenerationNumber = CLI::NonNegativeNumber.description("");

// binds an option to a std::optional, which stays empty unless the user gives the option
template <class T>
CLI::Option* add_optional(CLI::App* app, const std::string& name, std::optional<T>& target, const std::string& help) {
  return app->add_option_function<T>(
      name, [&target](const T& value) { target = value; }, help);
}

void add_common(CLI::App* sub, Common& common) {
  sub->add_option("--server", common.server, "evod address, host:port (default: $EVO_SERVER, else 127.0.0.1:7433)");
  sub->add_flag("--json", common.json, "print the response as protobuf JSON (one object per line for streams)");
}

// --- watch ---

// Follows a job to its end: progress line, state changes, final summary; the exit code says how it ended.
int watch(Client& client, const std::string& id, std::int64_t from, int every, bool json) {
  evo::ProgressLine progress(stdout, every);
  std::optional<v1::JobState> state;
  v1::Job last_job;
  std::optional<v1::GenerationReport> last_report;
  evo::client::WatchCallbacks callbacks;
  callbacks.on_event = [&](const v1::WatchJobEvent& event) {
    if (json) print_json(event);
    if (event.has_job()) {
      last_job = event.job();
      // a final state is told after the last progress line, below
      const std::string text = evo::client::state_change_text(event.job(), state);
      if (!json && !text.empty() && !evo::client::is_final(event.job().state())) progress.note(text);
      state = event.job().state();
    } else if (event.has_report()) {
      last_report = event.report();
      if (!json) progress.update(evo::progress_of(event.report(), last_job.generations_budget()));
    }
  };
  callbacks.on_reconnect = [&](const grpc::Status& s, int attempt) {
    const std::string text = "evoctl: the watch stream broke (" +
                             std::string(evo::client::status_code_name(s.error_code())) + ": " + s.error_message() +
                             "); reconnecting to " + client.address() + ", attempt " + std::to_string(attempt);
    if (json)
      std::fprintf(stderr, "%s\n", text.c_str());
    else
      progress.note(text);
  };
  const grpc::Status s = client.watch_job(id, from, callbacks);
  if (!s.ok()) return fail(s, client);

  if (!json) {
    if (last_report) progress.finish(evo::progress_of(*last_report, last_job.generations_budget()));
    std::string summary = evo::client::state_change_text(last_job, std::nullopt);
    if (!std::isnan(last_job.best_fitness()))
      summary += "; best " + evo::client::format_fitness(last_job.best_fitness()) + " (bred in generation " +
                 std::to_string(last_job.best_generation()) + ")";
    summary += ", " + std::to_string(last_job.generation()) + "/" + std::to_string(last_job.generations_budget()) +
               " generations, " + std::to_string(last_job.evaluations()) + " evaluations in " +
               evo::client::format_duration(last_job.running_seconds());
    std::printf("%s\n", summary.c_str());
  }
  switch (last_job.state()) {
    case v1::JOB_STATE_SUCCEEDED:
      return evo::client::kExitOk;
    case v1::JOB_STATE_CANCELLED:
      return evo::client::kExitCancelled;
    default:
      return evo::client::kExitError;
  }
}

// a job request that prints the job's new state (cancel, pause, resume, extend)
int change_state(Client& client, const std::function<grpc::Status(v1::Job*)>& call, const std::string& id, bool json) {
  v1::Job job;
  if (grpc::Status s = call(&job); !s.ok())
    return fail(
        s, client,
        s.error_code() == grpc::StatusCode::FAILED_PRECONDITION ? "`evoctl status " + id + "` shows its state" : "");
  if (json)
    print_json(job);
  else
    std::printf("%s %s%s\n", job.id().c_str(), evo::client::state_name(job.state()).c_str(),
                job.message().empty() ? "" : (": " + job.message()).c_str());
  return evo::client::kExitOk;
}

// a JSON number (the shortest digits that read back as the same float), or null for what JSON cannot hold
std::string json_number(float x) { return std::isfinite(x) ? fmt::format("{}", x) : "null"; }

}  // namespace

int main(int argc, char** argv) {
  Common common;
  CLI::App app{"evoctl: the command-line client of evod, the evo evolution-strategy service"};
  app.set_version_flag("--version", std::string("evoctl ") + evo::evo_version());
  app.require_subcommand(1);
  // --server and --json go before the subcommand or after it
  add_common(&app, common);
  app.footer(
      "Exit codes: 0 ok, 1 error, 2 usage or invalid argument, 3 not found, 4 wrong job state, 5 server not "
      "reachable, 6 resource exhausted, 7 watched job cancelled. See docs/EVOCTL.md.\n");
  std::function<int()> command;

  // submit
  std::string job_file;
  std::string preset_name;
  evo::SpecFlags flags;
  bool submit_watch = false;
  bool submit_quiet = false;
  int every = 10;
  {
    CLI::App* sub = app.add_subcommand("submit", "submit a job (a JSON job file, a preset, flags on top)");
    add_common(sub, common);
    auto* file_opt = sub->add_option("JOB_FILE", job_file, "job file: evo.v1.JobSpec in protobuf's JSON mapping");
    std::string presets;
    for (const auto& n : evo::client::preset_names()) presets += (presets.empty() ? "" : ", ") + n;
    sub->add_option("--preset", preset_name, "start from a named spec: " + presets)->excludes(file_opt);
    flags.add_to(*sub);
    sub->add_flag("--watch", submit_watch, "then watch the job to its end (exit code as `evoctl watch`)");
    sub->add_flag("-q,--quiet", submit_quiet, "print only the new job's id (for scripts: ID=$(evoctl submit -q ...))");
    sub->add_option("--every", every, "with --watch, off a terminal: a progress line every N generations")
        ->capture_default_str();
    sub->callback([&] {
      command = [&] {
        auto spec = evo::client::build_job_spec(job_file, preset_name, flags);
        if (!spec) return fail(spec.status());
        Client client = connect_to(common);
        v1::Job job;
        // a refused submit made no job: its state is not what to look at, the server's backends are
        if (grpc::Status s = client.submit_job(*spec, &job); !s.ok())
          return fail(s, client,
                      s.error_code() == grpc::StatusCode::FAILED_PRECONDITION
                          ? "`evoctl info` shows what this server has: its backends and its GPU"
                          : "");
        if (common.json)
          print_json(job);
        else if (submit_quiet)
          std::printf("%s\n", job.id().c_str());
        else
          std::printf("%s\n", evo::client::submitted_text(job).c_str());
        std::fflush(stdout);
        if (!submit_watch) return evo::client::kExitOk;
        return watch(client, job.id(), 0, every, common.json);
      };
    });
  }

  // list
  std::vector<std::string> list_states;
  std::vector<std::string> list_labels;
  int page_size = 0;
  bool list_all = false;
  std::string list_sort = "created";
  bool list_reverse = false;
  bool list_archived = false;
  bool list_include_archived = false;
  {
    CLI::App* sub = app.add_subcommand("list", "list jobs, oldest first (archived jobs hidden)");
    add_common(sub, common);
    sub->add_option("--state", list_states, "only jobs in this state (repeatable): queued, running, paused, ...");
    sub->add_option("--label", list_labels, "only jobs with this key=value label (repeatable)");
    sub->add_option("--page-size", page_size, "jobs per page (0: the server's 100)");
    sub->add_flag("--all", list_all, "follow every page");
    sub->add_option("--sort", list_sort,
                    "order of the rows: created (oldest first), fitness (best first), runtime (longest first), "
                    "generation (furthest first)")
        ->capture_default_str();
    sub->add_flag("--reverse", list_reverse, "the --sort order backwards");
    auto* archived = sub->add_flag("--archived", list_archived, "only archived jobs");
    sub->add_flag("--include-archived", list_include_archived, "archived jobs as well as the others")
        ->excludes(archived);
    sub->callback([&] {
      command = [&] {
        const auto order = evo::client::parse_job_order(list_sort);
        if (!order) return fail(order.status());
        v1::ListJobsRequest request;
        request.set_archived(list_archived           ? v1::ListJobsRequest::ARCHIVED_ONLY
                             : list_include_archived ? v1::ListJobsRequest::ARCHIVED_INCLUDED
                                                     : v1::ListJobsRequest::ARCHIVED_EXCLUDED);
        for (const auto& text : list_states) {
          auto state = evo::client::parse_state(text);
          if (!state) return fail(state.status());
          request.add_states(*state);
        }
        for (const auto& text : list_labels) {
          auto label = evo::parse_label(text);
          if (!label) return fail(label.status());
          (*request.mutable_labels())[label->first] = label->second;
        }
        request.set_page_size(page_size);
        Client client = connect_to(common);
        v1::ListJobsResponse response;
        if (grpc::Status s = client.list_jobs(request, list_all, &response); !s.ok()) return fail(s, client);
        evo::client::sort_jobs(*order, list_reverse, response.mutable_jobs());
        if (common.json) {
          print_json(response);
        } else {
          std::printf("%s", evo::client::jobs_table(response.jobs(), now_seconds()).c_str());
          if (!response.next_page_token().empty())
            std::fprintf(stderr, "evoctl: more jobs on the server: `evoctl list --all` shows every page\n");
        }
        return evo::client::kExitOk;
      };
    });
  }

  // status
  std::string job_id;
  {
    CLI::App* sub = app.add_subcommand("status", "show one job's record");
    add_common(sub, common);
    sub->add_option("JOB", job_id, "job id, e.g. job-000001")->required();
    sub->callback([&] {
      command = [&] {
        Client client = connect_to(common);
        v1::Job job;
        if (grpc::Status s = client.get_job(job_id, &job); !s.ok()) return fail(s, client);
        if (common.json)
          print_json(job);
        else
          std::printf("%s", evo::client::format_job(job, now_seconds()).c_str());
        return evo::client::kExitOk;
      };
    });
  }

  // watch
  std::int64_t from_generation = 0;
  {
    CLI::App* sub = app.add_subcommand("watch",
                                       "follow a job's progress to its end (exit 0 succeeded, 1 failed, 7 "
                                       "cancelled)");
    add_common(sub, common);
    sub->add_option("JOB", job_id, "job id")->required();
    auto* from = sub->add_option("--from", from_generation,
                                 "first generation report to show (0: the whole history; default: from the job's "
                                 "current generation)")
                     ->check(kGenerationNumber);
    sub->add_option("--every", every, "off a terminal: a progress line every N generations")->capture_default_str();
    sub->callback([&, from] {
      command = [&, from] {
        Client client = connect_to(common);
        // live by default: a long job's history is not replayed line by line
        std::int64_t start = from_generation;
        if (from->count() == 0) {
          v1::Job job;
          if (grpc::Status s = client.get_job(job_id, &job); !s.ok()) return fail(s, client);
          start = std::max<std::int64_t>(0, job.generation());
        }
        return watch(client, job_id, start, every, common.json);
      };
    });
  }

  // history
  std::vector<std::string> history_jobs;
  bool csv = false;
  {
    CLI::App* sub = app.add_subcommand(
        "history", "jobs' stored generation reports, as a table or CSV (with several jobs, a job column first)");
    add_common(sub, common);
    sub->add_option("JOB", history_jobs, "job ids")->required();
    sub->add_flag("--csv", csv, "CSV with a header row of GenerationReport's field names (every field)");
    sub->add_option("--from", from_generation, "first generation")->check(kGenerationNumber);
    sub->callback([&] {
      command = [&] {
        Client client = connect_to(common);
        // every job's history before anything is printed
        std::vector<evo::client::JobHistory> histories;
        for (const std::string& id : history_jobs) {
          evo::client::JobHistory& h = histories.emplace_back(evo::client::JobHistory{id, {}});
          if (grpc::Status s = client.get_history(id, from_generation, &h.history); !s.ok()) return fail(s, client);
        }
        if (!common.json) {
          std::printf("%s", evo::client::history_text(histories, csv).c_str());
        } else if (histories.size() == 1) {
          print_json(histories.front().history);
        } else {
          for (const auto& h : histories)
            fmt::print("{{\"job\":\"{}\",\"history\":{}}}\n", h.id, evo::client::to_json(h.history));
        }
        return evo::client::kExitOk;
      };
    });
  }

  // compare
  std::vector<std::string> compare_jobs;
  {
    CLI::App* sub =
        app.add_subcommand("compare", "jobs side by side: the spec fields in which they differ, and their results");
    add_common(sub, common);
    sub->add_option("JOB", compare_jobs, "two job ids or more")->required()->expected(2, -1);
    sub->callback([&] {
      command = [&] {
        Client client = connect_to(common);
        std::vector<evo::client::JobResult> results;
        for (const std::string& id : compare_jobs) {
          evo::client::JobResult r;
          if (grpc::Status s = client.get_job(id, &r.job); !s.ok()) return fail(s, client);
          // the last generation's report: its falls
          if (r.job.generation() >= 0) {
            v1::GetHistoryResponse last;
            if (grpc::Status s = client.get_history(id, r.job.generation(), &last); !s.ok()) return fail(s, client);
            if (!last.reports().empty()) r.last_report = last.reports(last.reports_size() - 1);
          }
          results.push_back(std::move(r));
        }
        if (!common.json) {
          std::printf("%s", evo::client::compare_text(results).c_str());
          return evo::client::kExitOk;
        }
        for (const auto& r : results)
          fmt::print("{{\"job\":{},\"last_report\":{}}}\n", evo::client::to_json(r.job),
                     r.last_report ? evo::client::to_json(*r.last_report) : "null");
        return evo::client::kExitOk;
      };
    });
  }

  // cancel, pause, resume
  using JobCall = grpc::Status (Client::*)(const std::string&, v1::Job*);
  const std::vector<std::tuple<const char*, const char*, JobCall>> state_calls = {
      {"cancel", "stop a job for good after its current generation", &Client::cancel_job},
      {"pause", "stop a queued or running job after its current generation, keeping its checkpoint",
       &Client::pause_job},
      {"resume", "queue a paused job again; it continues from its checkpoint", &Client::resume_job},
  };
  for (const auto& [name, help, call] : state_calls) {
    CLI::App* sub = app.add_subcommand(name, help);
    add_common(sub, common);
    sub->add_option("JOB", job_id, "job id")->required();
    sub->callback([&, call = call] {
      command = [&, call] {
        Client client = connect_to(common);
        return change_state(
            client, [&](v1::Job* job) { return (client.*call)(job_id, job); }, job_id, common.json);
      };
    });
  }

  // extend
  std::optional<std::int64_t> extend_generations;
  std::optional<float> extend_target;
  std::optional<double> extend_seconds;
  {
    CLI::App* sub = app.add_subcommand(
        "extend", "run a job that its budget ended further: it continues from its final state under the new budget");
    add_common(sub, common);
    sub->add_option("JOB", job_id, "job id")->required();
    add_optional(sub, "--generations", extend_generations, "new budget.generations");
    add_optional(sub, "--target-fitness", extend_target, "new budget.target_fitness");
    add_optional(sub, "--max-seconds", extend_seconds, "new budget.max_seconds, s");
    sub->callback([&] {
      command = [&] {
        if (!extend_generations && !extend_target && !extend_seconds) {
          std::fprintf(stderr, "evoctl: extend needs --generations, --target-fitness or --max-seconds\n");
          return evo::client::kExitUsage;
        }
        v1::ExtendJobRequest request;
        request.set_id(job_id);
        if (extend_generations) request.mutable_budget()->set_generations(*extend_generations);
        if (extend_target) request.mutable_budget()->set_target_fitness(*extend_target);
        if (extend_seconds) request.mutable_budget()->set_max_seconds(*extend_seconds);
        Client client = connect_to(common);
        return change_state(
            client, [&](v1::Job* job) { return client.extend_job(request, job); }, job_id, common.json);
      };
    });
  }

  // delete, archive, unarchive: each job named is tried in turn, and the exit code is the first failure's
  std::vector<std::string> job_ids;
  using JobsCall = std::function<grpc::Status(Client&, const std::string&, v1::Job*)>;
  const std::vector<std::tuple<const char*, const char*, JobsCall, const char*, const char*>> jobs_calls = {
      {"delete", "delete finished jobs with their history and champions",
       [](Client& c, const std::string& id, v1::Job* job) { return c.delete_job(id, job); }, "deleted",
       "`evoctl cancel {}` stops it; then delete it"},
      {"archive", "hide finished jobs from `evoctl list`, keeping all they hold",
       [](Client& c, const std::string& id, v1::Job* job) { return c.archive_job(id, true, job); }, "archived",
       "`evoctl status {}` shows its state"},
      {"unarchive", "take jobs out of the archive: `evoctl list` shows them again",
       [](Client& c, const std::string& id, v1::Job* job) { return c.archive_job(id, false, job); }, "unarchived",
       "`evoctl status {}` shows its state"},
  };
  for (const auto& [name, help, call, done, refused] : jobs_calls) {
    CLI::App* sub = app.add_subcommand(name, help);
    add_common(sub, common);
    sub->add_option("JOB", job_ids, "job ids")->required();
    sub->callback([&, call = call, done = done, refused = refused] {
      command = [&, call, done, refused] {
        Client client = connect_to(common);
        int rc = evo::client::kExitOk;
        for (const auto& id : job_ids) {
          v1::Job job;
          if (grpc::Status s = call(client, id, &job); !s.ok()) {
            const std::string hint =
                s.error_code() == grpc::StatusCode::FAILED_PRECONDITION ? fmt::format(fmt::runtime(refused), id) : "";
            const int code = fail(s, client, hint);
            if (rc == evo::client::kExitOk) rc = code;
          } else if (common.json) {
            print_json(job);
          } else {
            std::printf("%s %s (%s)\n", done, id.c_str(), evo::client::state_name(job.state()).c_str());
          }
        }
        return rc;
      };
    });
  }

  // label
  std::vector<std::string> label_set;
  std::vector<std::string> label_remove;
  {
    CLI::App* sub = app.add_subcommand("label", "set or remove a job's labels (any state)");
    add_common(sub, common);
    sub->add_option("JOB", job_id, "job id")->required();
    sub->add_option("LABEL", label_set, "key=value to set (a key the job has gets the new value)");
    sub->add_option("--remove", label_remove, "key to remove (repeatable)")->allow_extra_args(false);
    sub->callback([&] {
      command = [&] {
        if (label_set.empty() && label_remove.empty())
          return fail(evo::invalid_argument("label: give key=value labels to set or --remove KEY"));
        v1::UpdateJobLabelsRequest request;
        request.set_id(job_id);
        for (const auto& text : label_set) {
          auto label = evo::parse_label(text);
          if (!label) return fail(label.status());
          (*request.mutable_set())[label->first] = label->second;
        }
        for (const auto& key : label_remove) request.add_remove(key);
        Client client = connect_to(common);
        v1::Job job;
        if (grpc::Status s = client.update_job_labels(request, &job); !s.ok()) return fail(s, client);
        if (common.json)
          print_json(job);
        else
          std::printf("%s\n", evo::client::labels_text(job).c_str());
        return evo::client::kExitOk;
      };
    });
  }

  // champion
  std::string output_path;
  std::optional<std::int64_t> champion_generation;
  {
    CLI::App* sub = app.add_subcommand("champion", "download a job's champion file (checked against its SHA-256)");
    add_common(sub, common);
    sub->add_option("JOB", job_id, "job id")->required();
    sub->add_option("-o,--output", output_path, "file to write (default: JOB.champion.json)");
    add_optional(sub, "--generation", champion_generation, "the champion as of this generation (default: latest)")
        ->check(kGenerationNumber);
    sub->callback([&] {
      command = [&] {
        const std::string path = output_path.empty() ? job_id + ".champion.json" : output_path;
        Client client = connect_to(common);
        v1::DownloadChampionRequest request;
        request.set_id(job_id);
        if (champion_generation) request.set_generation(*champion_generation);
        v1::ChampionHeader header;
        evo::Status local;
        const grpc::Status s = evo::client::save_champion(client, request, path, &header, &local);
        if (!local.is_ok()) return fail(local);
        if (!s.ok())
          return fail(s, client,
                      s.error_code() == grpc::StatusCode::NOT_FOUND
                          ? "`evoctl status " + job_id + "` shows whether the job exists and has a finite fitness yet"
                          : "");
        if (common.json)
          print_json(header);
        else
          std::printf("%s\n", evo::client::champion_text(job_id, header, path).c_str());
        return evo::client::kExitOk;
      };
    });
  }

  // replay
  std::string champion_file;
  std::string trajectory_path;
  std::string html_path;
  {
    CLI::App* sub = app.add_subcommand("replay", "re-simulate a champion file here (no server) and check its fitness");
    sub->add_option("FILE", champion_file, "champion file")->required();
    sub->add_option("--trajectory", trajectory_path,
                    "walk champion: write body poses per frame (CSV, docs/PHYSICS.md)");
    sub->add_option("--html", html_path,
                    "walk champion: write one self-contained HTML page that shows it walking in 3D, with its gait "
                    "report (opens in a browser with no server and no network)");
    add_common(sub, common);  // --server is accepted for uniformity and ignored: a replay is local
    sub->callback([&] {
      command = [&] {
        const auto champion = evo::read_champion(champion_file);
        if (!champion) return fail(champion.status());
        if (!html_path.empty() && !evo::dashboard::page_built())
          return fail(evo::failed_precondition(std::string("--html: ") + evo::dashboard::kPageMissing));
        const auto r = evo::replay_champion(*champion);
        if (!r) return fail(r.status());
        // the trajectory and the 3D view are a robot's motion: an analytic champion has none
        for (const auto& [flag, path] :
             {std::pair{"--trajectory", &trajectory_path}, std::pair{"--html", &html_path}}) {
          if (!path->empty() && !r->motion)
            return fail(evo::invalid_argument(std::string(flag) +
                                              ": only a robot champion (task walk or goal) has a "
                                              "motion to write; this champion's task is " +
                                              champion->spec.task()));
        }
        const std::int64_t frames = r->motion ? r->motion->frames() : 0;
        if (!trajectory_path.empty()) {
          if (evo::Status s = evo::write_trajectory_csv(*r->model.robot, *r->motion, trajectory_path); !s.is_ok())
            return fail(s);
        }
        if (!html_path.empty()) {
          const std::string page = evo::dashboard::replay_page(evo::replay_scene_json(*champion, *r));
          if (evo::Status s = evo::write_file_atomically(html_path, page); !s.is_ok()) return fail(s);
        }
        if (common.json) {
          fmt::print(
              "{{\"task\":\"{}\",\"generation\":{},\"fitness\":{},\"recorded_fitness\":{},\"identical\":{},"
              "\"frames\":{},\"gait\":{}}}\n",
              champion->spec.task(), champion->generation, json_number(r->fitness), json_number(champion->fitness),
              r->identical, frames, r->gait ? evo::sim::gait_report_json(*r->gait) : "null");
        } else {
          fmt::print("replay: {} from generation {}: fitness {}, recorded {}: {}\n", champion->spec.task(),
                     champion->generation, r->fitness, champion->fitness, r->identical ? "identical" : "DIFFERENT");
          if (!trajectory_path.empty()) fmt::print("trajectory: {} frames written to {}\n", frames, trajectory_path);
          if (!html_path.empty()) fmt::print("3D replay: {}\n", html_path);
          if (r->gait) fmt::print("{}", evo::sim::gait_report_text(*r->gait, r->model.check));
        }
        return r->identical ? evo::client::kExitOk : evo::client::kExitError;
      };
    });
  }

  // dashboard
  std::string listen_address = std::string(evo::dashboard::kDefaultListen);
  int max_connections = evo::dashboard::ServerOptions().max_connections;
  {
    CLI::App* sub = app.add_subcommand(
        "dashboard", "serve the web dashboard of evod's jobs on this machine: live plots, the champion in 3D");
    add_common(sub, common);
    sub->add_option("--listen", listen_address, "host:port to serve the page on (port 0: any free port)")
        ->capture_default_str();
    sub->add_option("--max-connections", max_connections,
                    "requests served at once, open pages' live streams included; in [4, 65536]")
        ->capture_default_str()
        ->check(CLI::Range(4, 65536).description(""));
    sub->callback([&] {
      command = [&] {
        auto options = evo::dashboard::parse_listen(listen_address);
        if (!options) return fail(options.status());
        options->max_connections = max_connections;
        const std::string server = evo::client::server_address(common.server);
        return evo::dashboard::run_dashboard([server] { return evo::client::connect(server); }, *options, server);
      };
    });
  }

  // fields
  bool fields_markdown = false;
  {
    CLI::App* sub = app.add_subcommand(
        "fields", "list the job spec's fields: flag, default, limit (job files use the FIELD names, nested)");
    sub->add_flag("--markdown", fields_markdown, "as a Markdown table (docs/JOB_SPEC.md)");
    sub->callback([&] {
      command = [&] {
        std::printf("%s", evo::client::spec_fields_text(fields_markdown).c_str());
        return evo::client::kExitOk;
      };
    });
  }

  // info
  {
    CLI::App* sub = app.add_subcommand("info", "what the server is and holds");
    add_common(sub, common);
    sub->callback([&] {
      command = [&] {
        Client client = connect_to(common);
        v1::ServerInfo info;
        if (grpc::Status s = client.get_server_info(&info); !s.ok()) return fail(s, client);
        if (common.json)
          print_json(info);
        else
          std::printf("%s", evo::client::format_server_info(info, client.address(), now_seconds()).c_str());
        return evo::client::kExitOk;
      };
    });
  }

  if (const auto rc = evo::parse_command_line(app, argc, argv)) return *rc;
  return command ? command() : evo::client::kExitUsage;
}
