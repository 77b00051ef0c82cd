// evod end to end over gRPC: a real server on a loopback port, driven through the generated
// client. Every served job is checked against the same spec run in-process by the engine: the
// history and the champion must be the same bits, however the job was watched, paused, stopped
// or killed on the way.
#include <gtest/gtest.h>

#include <google/protobuf/util/json_util.h>
#include <grpcpp/generic/generic_stub.h>

#include <cmath>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <mutex>
#include <thread>

#include "es/engine.hpp"
#include "evo/atomic_file.hpp"
#include "evo/champion.hpp"
#include "evo/job_spec.hpp"
#include "evo/sha256.hpp"
#include "evod_process.hpp"
#include "gpu/device_info.hpp"
#include "jobs/job_manager.hpp"
#include "sim/replay.hpp"

namespace evo {
namespace {

using testing::context_for;
using testing::EvodProcess;
using testing::TempDir;

// The generations of `spec` run in-process, and the final state.
struct Reference {
  std::vector<es::GenerationStats> stats;  // [g] for generation g
  es::Snapshot last;
};

Reference reference_run(const v1::JobSpec& wire) {
  Reference r;
  auto model = compile_job(wire);
  EXPECT_TRUE(model) << model.status().message();
  auto engine = es::make_cpu_engine(*model, nullptr);
  EXPECT_TRUE(engine) << engine.status().message();
  auto stats = (*engine)->start();
  r.stats.push_back(*stats);
  while (stats->generation < model->generations) r.stats.push_back(*(stats = (*engine)->step()));
  r.last = *(*engine)->snapshot();
  return r;
}

template <class T>
bool same_bits(T a, T b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

// Every deterministic field of a served report against the in-process statistics.
::testing::AssertionResult same_generation(const v1::GenerationReport& r, const es::GenerationStats& s) {
  if (r.generation() == s.generation && r.evaluations() == s.evaluations && same_bits(r.max(), s.max) &&
      same_bits(r.min(), s.min) && same_bits(r.mean(), s.mean) && same_bits(r.std(), s.std) && r.finite() == s.finite &&
      same_bits(r.best_ever(), s.best_ever) && r.best_ever_generation() == s.best_ever_generation) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "generation " << s.generation << ": served max " << r.max() << " mean "
                                       << r.mean() << " best " << r.best_ever() << ", in-process max " << s.max
                                       << " mean " << s.mean << " best " << s.best_ever;
}

void expect_history_matches(const std::vector<v1::GenerationReport>& reports, const Reference& ref,
                            std::int64_t from = 0) {
  ASSERT_EQ(reports.size(), ref.stats.size() - static_cast<std::size_t>(from));
  for (std::size_t i = 0; i < reports.size(); ++i) {
    EXPECT_TRUE(same_generation(reports[i], ref.stats[i + static_cast<std::size_t>(from)]));
  }
}

v1::JobSpec analytic_spec(const std::string& task, int dimensions, int population, std::int64_t generations,
                          std::uint64_t seed) {
  v1::JobSpec s;
  s.set_name(task + " test");
  (*s.mutable_labels())["suite"] = "evod-test";
  s.set_task(task);
  s.set_dimensions(dimensions);
  s.mutable_es()->set_population(population);
  s.mutable_es()->set_offspring(population + 3);
  s.mutable_budget()->set_generations(generations);
  s.set_seed(seed);
  s.set_backend("cpu");
  return s;
}

// A job long enough (a few seconds on one core) to be interrupted mid-run.
v1::JobSpec long_spec() { return analytic_spec("rastrigin", 20000, 31, 300, 77); }

v1::Job submit(EvodProcess& evod, const v1::JobSpec& spec) {
  v1::Job job;
  const grpc::Status s = evod.stub().SubmitJob(context_for(10).get(), spec, &job);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return job;
}

v1::Job get(EvodProcess& evod, const std::string& id) {
  v1::JobRequest request;
  request.set_id(id);
  v1::Job job;
  const grpc::Status s = evod.stub().GetJob(context_for(10).get(), request, &job);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return job;
}

// Polls until `done(job)` holds; fails the test after `seconds`.
template <class Pred>
v1::Job wait_for(EvodProcess& evod, const std::string& id, Pred done, int seconds = 120) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  v1::Job job = get(evod, id);
  while (!done(job) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    job = get(evod, id);
  }
  EXPECT_TRUE(done(job)) << id << " is still " << v1::JobState_Name(job.state()) << " at generation "
                         << job.generation();
  return job;
}

bool is_final(const v1::Job& job) {
  return job.state() == v1::JOB_STATE_SUCCEEDED || job.state() == v1::JOB_STATE_FAILED ||
         job.state() == v1::JOB_STATE_CANCELLED;
}

// A whole WatchJob stream: the reports and the records, in arrival order.
struct Watched {
  std::vector<v1::GenerationReport> reports;
  std::vector<v1::Job> records;
  grpc::Status status;
};

Watched watch(EvodProcess& evod, const std::string& id, std::int64_t from) {
  v1::WatchJobRequest request;
  request.set_id(id);
  request.set_from_generation(from);
  auto context = context_for(180);
  auto reader = evod.stub().WatchJob(context.get(), request);
  Watched w;
  v1::WatchJobEvent event;
  while (reader->Read(&event)) {
    if (event.has_report()) w.reports.push_back(event.report());
    if (event.has_job()) w.records.push_back(event.job());
  }
  w.status = reader->Finish();
  return w;
}

v1::GetHistoryResponse history_page(EvodProcess& evod, const std::string& id) {
  v1::GetHistoryRequest request;
  request.set_id(id);
  v1::GetHistoryResponse response;
  const grpc::Status s = evod.stub().GetHistory(context_for(10).get(), request, &response);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return response;
}

std::vector<v1::GenerationReport> history(EvodProcess& evod, const std::string& id) {
  const v1::GetHistoryResponse response = history_page(evod, id);
  return {response.reports().begin(), response.reports().end()};
}

struct Download {
  v1::ChampionHeader header;
  std::string bytes;
  grpc::Status status;
};

Download download(EvodProcess& evod, const std::string& id, std::optional<std::int64_t> generation = {}) {
  v1::DownloadChampionRequest request;
  request.set_id(id);
  if (generation) request.set_generation(*generation);
  auto context = context_for(30);
  auto reader = evod.stub().DownloadChampion(context.get(), request);
  Download d;
  v1::ChampionChunk chunk;
  while (reader->Read(&chunk)) {
    if (chunk.has_header()) d.header = chunk.header();
    d.bytes += chunk.data();
  }
  d.status = reader->Finish();
  return d;
}

// The champion a served job ended with is the in-process one, and its file is intact.
void expect_champion_matches(EvodProcess& evod, const std::string& id, const Reference& ref) {
  const Download d = download(evod, id);
  ASSERT_TRUE(d.status.ok()) << d.status.error_message();
  EXPECT_EQ(d.header.total_bytes(), d.bytes.size());
  EXPECT_EQ(d.header.sha256(), sha256_hex(d.bytes));
  const auto champion = parse_champion(d.bytes, "download");
  ASSERT_TRUE(champion) << champion.status().message();
  EXPECT_EQ(champion->job_id, id);
  EXPECT_TRUE(same_bits(champion->fitness, ref.last.champion.fitness));
  EXPECT_EQ(champion->generation, ref.last.champion.generation);
  EXPECT_EQ(d.header.bred_generation(), ref.last.champion.generation);
  ASSERT_EQ(champion->genes.size(), ref.last.champion_genes.size());
  EXPECT_EQ(std::memcmp(champion->genes.data(), ref.last.champion_genes.data(), champion->genes.size() * 4), 0);
}

class Evod : public ::testing::Test {
 protected:
  std::string state() const { return dir_.path() + "/state"; }
  TempDir dir_;
};

TEST_F(Evod, TheInfoLogHasALineACheckpointNotAGeneration) {
  EvodProcess evod(state(), {"--checkpoint-every", "100", "--checkpoint-seconds", "0"});
  ASSERT_TRUE(evod.start());
  const v1::Job job = submit(evod, analytic_spec("sphere", 10, 10, 300, 3));
  ASSERT_TRUE(watch(evod, job.id(), 0).status.ok());
  evod.stop();
  std::ifstream log(state() + ".log");
  int checkpoints = 0, generations = 0;
  for (std::string line; std::getline(log, line);) {
    if (line.find(job.id() + ": checkpoint at generation ") != std::string::npos) ++checkpoints;
    if (line.find(job.id() + ": generation ") != std::string::npos) ++generations;
  }
  EXPECT_EQ(checkpoints, 4);  // generations 0, 100, 200 and 300
  EXPECT_EQ(generations, 0);  // each generation's line is at debug
}

TEST_F(Evod, ServesAJobWhoseHistoryAndChampionAreTheInProcessRunsBitForBit) {
  EvodProcess evod(state(), {"--checkpoint-every", "4", "--checkpoint-seconds", "0"});
  ASSERT_TRUE(evod.start());
  const v1::JobSpec spec = analytic_spec("sphere", 13, 17, 25, 5);
  const v1::Job job = submit(evod, spec);
  EXPECT_EQ(job.id(), "job-000001");
  EXPECT_EQ(job.genome_length(), 13);

  // from the start: the first record, every generation once in order, then the final record
  const Watched all = watch(evod, job.id(), 0);
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  const Reference ref = reference_run(spec);
  expect_history_matches(all.reports, ref);
  ASSERT_FALSE(all.records.empty());
  EXPECT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(all.records.back().message(), "generations");
  EXPECT_EQ(all.records.back().generation(), 25);

  // from a middle generation of the finished job, and the stored history
  const Watched middle = watch(evod, job.id(), 11);
  ASSERT_TRUE(middle.status.ok());
  expect_history_matches(middle.reports, ref, 11);
  expect_history_matches(history(evod, job.id()), ref);

  // the champion downloads intact, is the in-process one, and replays to its fitness
  expect_champion_matches(evod, job.id(), ref);
  const Download d = download(evod, job.id());
  const auto champion = parse_champion(d.bytes, "download");
  ASSERT_TRUE(champion);
  const auto replayed = replay_champion(*champion);
  ASSERT_TRUE(replayed) << replayed.status().message();
  EXPECT_TRUE(replayed->identical);

  // an earlier champion: the one kept at or before generation 9 (checkpoints every 4)
  const Download early = download(evod, job.id(), 9);
  ASSERT_TRUE(early.status.ok()) << early.status.error_message();
  EXPECT_LE(early.header.as_of_generation(), 9);
  EXPECT_TRUE(same_bits(early.header.fitness(),
                        ref.stats[static_cast<std::size_t>(early.header.as_of_generation())].best_ever));
  EXPECT_EQ(evod.stop(SIGTERM), 0);
}

TEST_F(Evod, EachBudgetLimitEndsAJobAndIsNamed) {
  EvodProcess evod(state(), {"--worker-threads", "1", "--max-running-jobs", "2"});
  ASSERT_TRUE(evod.start());
  // target fitness: sphere reaches -5 long before its 100000 generations
  v1::JobSpec target = analytic_spec("sphere", 5, 20, 100000, 4);
  target.mutable_budget()->set_target_fitness(-5.0f);
  // wall time: half a second of a job that would take minutes
  v1::JobSpec timed = long_spec();
  timed.mutable_budget()->set_generations(1000000);
  timed.mutable_budget()->set_max_seconds(0.5);
  const v1::Job a = submit(evod, target);
  const v1::Job b = submit(evod, timed);
  const v1::Job reached = wait_for(evod, a.id(), [](const v1::Job& j) { return is_final(j); });
  EXPECT_EQ(reached.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(reached.message(), "target_fitness");
  EXPECT_GE(reached.best_fitness(), -5.0f);
  EXPECT_LT(reached.generation(), 100000);
  const std::vector<v1::GenerationReport> h = history(evod, a.id());
  ASSERT_GE(h.size(), 2u);  // generation 0 of a 5-gene sphere is far from -5
  EXPECT_GE(h.back().best_ever(), -5.0f);
  EXPECT_LT(h[h.size() - 2].best_ever(), -5.0f);  // it stopped at the first generation that reached it
  const v1::Job timed_out = wait_for(evod, b.id(), [](const v1::Job& j) { return is_final(j); });
  EXPECT_EQ(timed_out.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(timed_out.message(), "max_seconds");
  EXPECT_GE(timed_out.running_seconds(), 0.5);
  EXPECT_LT(timed_out.running_seconds(), 30.0);
}

TEST_F(Evod, PausedAndResumedJobEndsAsIfNeverPaused) {
  EvodProcess evod(state(), {"--checkpoint-every", "1000", "--worker-threads", "1"});
  ASSERT_TRUE(evod.start());
  const v1::JobSpec spec = long_spec();
  const v1::Job job = submit(evod, spec);
  wait_for(evod, job.id(), [](const v1::Job& j) { return j.generation() >= 10; });

  v1::JobRequest request;
  request.set_id(job.id());
  v1::Job paused;
  ASSERT_TRUE(evod.stub().PauseJob(context_for(10).get(), request, &paused).ok());
  paused = wait_for(evod, job.id(), [](const v1::Job& j) { return j.state() == v1::JOB_STATE_PAUSED; });
  ASSERT_LT(paused.generation(), 300) << "the job ended before it could be paused: make it longer";
  EXPECT_EQ(paused.checkpoint_generation(), paused.generation());  // the pause wrote a checkpoint
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(get(evod, job.id()).generation(), paused.generation());  // and nothing runs while paused

  v1::Job resumed;
  ASSERT_TRUE(evod.stub().ResumeJob(context_for(10).get(), request, &resumed).ok());
  const Watched rest = watch(evod, job.id(), static_cast<std::int64_t>(paused.generation()) + 1);
  ASSERT_TRUE(rest.status.ok()) << rest.status.error_message();
  EXPECT_EQ(rest.records.back().state(), v1::JOB_STATE_SUCCEEDED);
  const Reference ref = reference_run(spec);
  expect_history_matches(rest.reports, ref, paused.generation() + 1);
  expect_history_matches(history(evod, job.id()), ref);
  expect_champion_matches(evod, job.id(), ref);
}

TEST_F(Evod, StoppedAndKilledServerResumesTheJobToTheSameEnd) {
  const v1::JobSpec spec = long_spec();
  std::string id;
  std::int64_t stopped_at = 0;
  std::int64_t killed_at = 0;
  {
    EvodProcess evod(state(), {"--checkpoint-every", "7", "--checkpoint-seconds", "0", "--worker-threads", "1"});
    ASSERT_TRUE(evod.start());
    id = submit(evod, spec).id();
    wait_for(evod, id, [](const v1::Job& j) { return j.generation() >= 5; });
    EXPECT_EQ(evod.stop(SIGTERM), 0);  // checkpoints the running job and exits cleanly
  }
  {
    // on disk between the two servers: still live, checkpointed at the generation it stopped after
    v1::Job stored;
    const auto bytes = read_file(state() + "/jobs/" + id + "/job.pb");
    ASSERT_TRUE(bytes && stored.ParseFromString(*bytes));
    EXPECT_EQ(stored.state(), v1::JOB_STATE_RUNNING);
    EXPECT_EQ(stored.checkpoint_generation(), stored.generation());
    EXPECT_EQ(stored.message(), "evod stopped after generation " + std::to_string(stored.generation()));
    stopped_at = stored.generation();
    EXPECT_GE(stopped_at, 5);
  }
  {
    EvodProcess evod(state(), {"--checkpoint-every", "7", "--checkpoint-seconds", "0", "--worker-threads", "1"});
    ASSERT_TRUE(evod.start());
    const v1::Job running = wait_for(evod, id, [&](const v1::Job& j) { return j.generation() >= stopped_at + 20; });
    ASSERT_FALSE(is_final(running)) << "the job ended before it could be killed: make it longer";
    evod.kill_now();  // kill -9 between checkpoints: the generations since the last one are lost
    killed_at = running.generation();
  }
  {
    v1::Job stored;
    const auto bytes = read_file(state() + "/jobs/" + id + "/job.pb");
    ASSERT_TRUE(bytes && stored.ParseFromString(*bytes));
    EXPECT_GT(stored.checkpoint_generation(), stopped_at);  // it checkpointed after the restart
    EXPECT_LE(stored.checkpoint_generation(), killed_at);
  }
  EvodProcess evod(state(), {"--checkpoint-every", "7", "--checkpoint-seconds", "0", "--worker-threads", "1"});
  ASSERT_TRUE(evod.start());
  const Watched all = watch(evod, id, 0);
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  EXPECT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED);
  const Reference ref = reference_run(spec);
  expect_history_matches(all.reports, ref);
  expect_champion_matches(evod, id, ref);
}

// A job of each distribution strategy stopped mid-run resumes from its checkpoint and serves
// the in-process run's history, the centre's fitness included, and champion.
TEST_F(Evod, DistributionStrategyJobsResumeAfterAStopAndServeTheInProcessRun) {
  for (const char* strategy : {"openai-es", "pgpe"}) {
    v1::JobSpec spec = analytic_spec("rastrigin", 20000, 30, 40, 9);
    spec.mutable_es()->clear_offspring();  // the GA's
    spec.mutable_es()->set_strategy(strategy);
    const std::vector<std::string> flags = {"--checkpoint-every", "3", "--checkpoint-seconds", "0",
                                            "--worker-threads",   "1"};
    std::string id;
    {
      EvodProcess evod(state() + strategy, flags);
      ASSERT_TRUE(evod.start());
      id = submit(evod, spec).id();
      const v1::Job running = wait_for(evod, id, [](const v1::Job& j) { return j.generation() >= 5; });
      ASSERT_FALSE(is_final(running)) << "the job ended before it could be stopped: make it longer";
      EXPECT_EQ(evod.stop(SIGTERM), 0);
    }
    EvodProcess evod(state() + strategy, flags);
    ASSERT_TRUE(evod.start());
    const Watched all = watch(evod, id, 0);
    ASSERT_TRUE(all.status.ok()) << all.status.error_message();
    EXPECT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED) << strategy;
    const Reference ref = reference_run(spec);
    expect_history_matches(all.reports, ref);
    for (const v1::GenerationReport& r : all.reports) {
      EXPECT_TRUE(same_bits(r.center_fitness(), ref.stats[static_cast<std::size_t>(r.generation())].center_fitness))
          << strategy << " generation " << r.generation();
    }
    expect_champion_matches(evod, id, ref);
  }
}

// On a GPU machine: a CUDA job killed mid-run resumes (its checkpoint restored into the CUDA
// engine) and ends with the CPU reference's history and champion. Skips without a device.
// evoctl watch across a kill -9 and a restart on the same address: it reconnects from the last
// generation it showed and prints every generation exactly once, the recomputed ones included.
TEST_F(Evod, EvoctlWatchReconnectsAcrossAKilledServerAndMissesNothing) {
  const std::string address = "127.0.0.1:" + std::to_string(testing::free_port());
  const std::vector<std::string> flags = {"--checkpoint-every", "7", "--checkpoint-seconds", "0",
                                          "--worker-threads",   "1"};
  const v1::JobSpec spec = long_spec();
  auto first = std::make_unique<EvodProcess>(state(), flags, address);
  ASSERT_TRUE(first->start());
  const std::string id = submit(*first, spec).id();

  // the watch runs in the background, printing one JSON event per line
  const std::string out = dir_.path() + "/watch.jsonl";
  std::FILE* watch_pipe = popen((std::string(EVOCTL_PATH) + " watch " + id + " --from 0 --json --server " + address +
                                 " > " + out + " 2>" + dir_.path() + "/watch.err")
                                    .c_str(),
                                "r");
  ASSERT_NE(watch_pipe, nullptr);
  const v1::Job before = wait_for(*first, id, [](const v1::Job& j) { return j.generation() >= 40; });
  ASSERT_FALSE(is_final(before)) << "the job ended before evod could be killed: make it longer";
  first->kill_now();
  first.reset();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the watch sees the stream break
  EvodProcess second(state(), flags, address);
  ASSERT_TRUE(second.start());
  const int status = pclose(watch_pipe);
  EXPECT_EQ(WEXITSTATUS(status), 0);

  // every generation once, in order, and the same bits as the in-process run
  std::ifstream lines(out);
  std::string line;
  std::vector<v1::GenerationReport> reports;
  while (std::getline(lines, line)) {
    v1::WatchJobEvent event;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(line, &event).ok()) << line;
    if (event.has_report()) reports.push_back(event.report());
  }
  const Reference ref = reference_run(spec);
  expect_history_matches(reports, ref);
  std::ifstream err(dir_.path() + "/watch.err");
  const std::string said((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(said.find("reconnecting"), std::string::npos) << said;  // it did lose the stream
}

TEST_F(Evod, CudaJobKilledMidRunEndsAsTheCpuReference) {
  const std::optional<gpu::DeviceInfo> device = gpu::cuda_device_info();
  if (!device) GTEST_SKIP() << "no CUDA device";
  v1::JobSpec spec = analytic_spec("rastrigin", 1000, 31, 20000, 9);
  spec.set_backend("cuda");
  std::string id;
  {
    EvodProcess evod(state(), {"--checkpoint-every", "500", "--checkpoint-seconds", "0"});
    ASSERT_TRUE(evod.start());
    id = submit(evod, spec).id();
    const v1::Job running = wait_for(evod, id, [](const v1::Job& j) { return j.generation() >= 1200; });
    EXPECT_EQ(running.backend(), "cuda");
    EXPECT_EQ(running.device(), device->name);
    EXPECT_TRUE(running.controllers().empty());  // an analytic task has none
    v1::ServerInfo info;
    ASSERT_TRUE(evod.stub().GetServerInfo(context_for(10).get(), {}, &info).ok());
    EXPECT_EQ(info.device_name(), device->name);
    EXPECT_EQ(info.device_memory_reserved(), running.state_bytes());
    ASSERT_FALSE(is_final(running)) << "the job ended before it could be killed: make it longer";
    evod.kill_now();
  }
  EvodProcess evod(state(), {"--checkpoint-every", "500", "--checkpoint-seconds", "0"});
  ASSERT_TRUE(evod.start());
  const Watched all = watch(evod, id, 0);
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  EXPECT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED) << all.records.back().message();
  const Reference ref = reference_run(spec);
  expect_history_matches(all.reports, ref);
  expect_champion_matches(evod, id, ref);
}

TEST_F(Evod, AFastJobKeepsAChampionEveryCheckpointEveryGenerations) {
  // checkpoints only at generation 0 and at the end (the job takes far less than 1000 s), champions still
  // every 5 generations at which the champion changed
  EvodProcess evod(state(), {"--checkpoint-every", "5", "--checkpoint-seconds", "1000"});
  ASSERT_TRUE(evod.start());
  const v1::JobSpec spec = analytic_spec("sphere", 13, 17, 30, 5);
  const v1::Job job = submit(evod, spec);
  const v1::Job done = wait_for(evod, job.id(), [](const v1::Job& j) { return is_final(j); });
  EXPECT_EQ(done.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(done.checkpoint_generation(), 30);  // the final state is kept, and the record says so
  const Reference ref = reference_run(spec);
  for (const std::int64_t g : {12, 27}) {
    const Download d = download(evod, job.id(), g);
    ASSERT_TRUE(d.status.ok()) << d.status.error_message();
    // the latest multiple of 5 at or before g at which the champion changed
    std::int64_t expected = 0;
    for (std::int64_t k = 5; k <= g; k += 5) {
      if (ref.stats[static_cast<std::size_t>(k)].best_ever_generation > expected) expected = k;
    }
    EXPECT_GT(expected, 0) << "sphere's champion should improve within the first generations";
    EXPECT_EQ(d.header.as_of_generation(), expected) << "asked for generation " << g;
    EXPECT_TRUE(same_bits(d.header.fitness(), ref.stats[static_cast<std::size_t>(expected)].best_ever));
  }
}

TEST_F(Evod, ExtendedJobEndsAsIfItsBudgetHadBeenLargerFromTheStart) {
  const v1::JobSpec spec = analytic_spec("sphere", 13, 17, 12, 5);
  v1::JobSpec longer = spec;
  longer.mutable_budget()->set_generations(25);
  std::string id;
  {
    EvodProcess evod(state(), {"--checkpoint-every", "4", "--checkpoint-seconds", "0"});
    ASSERT_TRUE(evod.start());
    id = submit(evod, spec).id();
    EXPECT_EQ(wait_for(evod, id, [](const v1::Job& j) { return is_final(j); }).state(), v1::JOB_STATE_SUCCEEDED);
    EXPECT_EQ(evod.stop(SIGTERM), 0);
  }
  // the final state survives a restart
  EvodProcess evod(state(), {"--checkpoint-every", "4", "--checkpoint-seconds", "0"});
  ASSERT_TRUE(evod.start());
  const auto extend = [&](const std::string& job_id, const v1::Budget& budget, v1::Job* answer) {
    v1::ExtendJobRequest request;
    request.set_id(job_id);
    *request.mutable_budget() = budget;
    return evod.stub().ExtendJob(context_for(10).get(), request, answer);
  };
  v1::Job answer;
  v1::Budget budget;
  grpc::Status s = extend(id, budget, &answer);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("budget.generations"), std::string::npos) << s.error_message();
  budget.set_generations(0);
  s = extend(id, budget, &answer);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("budget.generations = 0"), std::string::npos) << s.error_message();
  budget.set_generations(12);
  s = extend(id, budget, &answer);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("already reached"), std::string::npos) << s.error_message();
  EXPECT_EQ(extend("job-999999", budget, &answer).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(get(evod, id).state(), v1::JOB_STATE_SUCCEEDED);  // the refusals changed nothing

  budget.set_generations(25);
  ASSERT_TRUE(extend(id, budget, &answer).ok());
  EXPECT_EQ(answer.generations_budget(), 25);
  EXPECT_EQ(answer.spec().budget().generations(), 25);
  const Watched rest = watch(evod, id, 13);
  ASSERT_TRUE(rest.status.ok()) << rest.status.error_message();
  EXPECT_EQ(rest.records.back().state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(rest.records.back().generation(), 25);
  const Reference ref = reference_run(longer);
  expect_history_matches(rest.reports, ref, 13);
  expect_history_matches(history(evod, id), ref);
  expect_champion_matches(evod, id, ref);

  // only a job that its budget ended continues
  const v1::Job running = submit(evod, long_spec());
  wait_for(evod, running.id(), [](const v1::Job& j) { return j.state() == v1::JOB_STATE_RUNNING; });
  budget.set_generations(1000);
  s = extend(running.id(), budget, &answer);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("SUCCEEDED"), std::string::npos) << s.error_message();
}

TEST_F(Evod, CancelStopsAJobForGoodAndKeepsItsChampion) {
  // options from a config file as well as from flags
  const std::string config = dir_.path() + "/evod.toml";
  ASSERT_TRUE(write_file_atomically(config, "max-running-jobs = 1\nworker-threads = 1\n").is_ok());
  EvodProcess evod(state(), {"--config", config});
  ASSERT_TRUE(evod.start());
  const v1::Job first = submit(evod, long_spec());
  const v1::Job second = submit(evod, analytic_spec("sphere", 5, 4, 3, 1));
  EXPECT_EQ(second.state(), v1::JOB_STATE_QUEUED);  // one run slot: it waits behind the first

  v1::JobRequest request;
  request.set_id(second.id());
  v1::Job cancelled;
  ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &cancelled).ok());
  EXPECT_EQ(cancelled.state(), v1::JOB_STATE_CANCELLED);  // queued: at once
  EXPECT_EQ(evod.stub().CancelJob(context_for(10).get(), request, &cancelled).error_code(),
            grpc::StatusCode::FAILED_PRECONDITION);

  wait_for(evod, first.id(), [](const v1::Job& j) { return j.generation() >= 3; });
  request.set_id(first.id());
  ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &cancelled).ok());
  const v1::Job ended = wait_for(evod, first.id(), [](const v1::Job& j) { return is_final(j); });
  EXPECT_EQ(ended.state(), v1::JOB_STATE_CANCELLED);
  EXPECT_LT(ended.generation(), 300);
  const Download d = download(evod, first.id());
  ASSERT_TRUE(d.status.ok()) << d.status.error_message();
  EXPECT_EQ(d.header.as_of_generation(), ended.generation());

  // a cancel that arrives while a pause is under way still ends the job for good
  const v1::Job third = submit(evod, long_spec());
  wait_for(evod, third.id(), [](const v1::Job& j) { return j.generation() >= 2; });
  request.set_id(third.id());
  v1::Job answer;
  ASSERT_TRUE(evod.stub().PauseJob(context_for(10).get(), request, &answer).ok());
  ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &answer).ok());
  EXPECT_EQ(wait_for(evod, third.id(), [](const v1::Job& j) { return is_final(j); }).state(), v1::JOB_STATE_CANCELLED);

  v1::ListJobsRequest list;
  list.add_states(v1::JOB_STATE_CANCELLED);
  (*list.mutable_labels())["suite"] = "evod-test";
  list.set_page_size(1);
  v1::ListJobsResponse page;
  ASSERT_TRUE(evod.stub().ListJobs(context_for(10).get(), list, &page).ok());
  ASSERT_EQ(page.jobs_size(), 1);
  EXPECT_EQ(page.jobs(0).id(), first.id());
  list.set_page_token(page.next_page_token());
  ASSERT_TRUE(evod.stub().ListJobs(context_for(10).get(), list, &page).ok());
  ASSERT_EQ(page.jobs_size(), 1);
  EXPECT_EQ(page.jobs(0).id(), second.id());
  list.set_page_token(page.next_page_token());
  list.set_page_size(10);
  ASSERT_TRUE(evod.stub().ListJobs(context_for(10).get(), list, &page).ok());
  ASSERT_EQ(page.jobs_size(), 1);
  EXPECT_EQ(page.jobs(0).id(), third.id());
  EXPECT_TRUE(page.next_page_token().empty());
}

// A walk job whose generations take about a second on one thread: evod can be killed between a request and the
// end of the generation it waits for.
v1::JobSpec slow_walk_spec() {
  v1::JobSpec spec;
  (*spec.mutable_labels())["suite"] = "evod-test";
  spec.set_task("walk");
  spec.mutable_walk()->set_robot("humanoid");
  spec.mutable_walk()->set_hidden(4);
  spec.mutable_walk()->set_seconds(20.0f);
  spec.mutable_es()->set_population(8);
  spec.mutable_budget()->set_generations(1000);
  return spec;
}

TEST_F(Evod, ACancelOrPauseAnsweredBeforeACrashHoldsAfterTheRestart) {
  const std::vector<std::string> flags = {"--max-running-jobs", "2",   "--worker-threads", "1",
                                          "--checkpoint-every", "1000"};
  std::string cancelled_id, paused_id;
  {
    EvodProcess evod(state(), flags);
    ASSERT_TRUE(evod.start());
    cancelled_id = submit(evod, slow_walk_spec()).id();
    paused_id = submit(evod, slow_walk_spec()).id();
    for (const std::string& id : {cancelled_id, paused_id}) {
      wait_for(evod, id, [](const v1::Job& j) { return j.state() == v1::JOB_STATE_RUNNING && j.generation() >= 0; });
    }
    v1::JobRequest request;
    v1::Job answer;
    request.set_id(cancelled_id);
    ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &answer).ok());
    request.set_id(paused_id);
    ASSERT_TRUE(evod.stub().PauseJob(context_for(10).get(), request, &answer).ok());
    evod.kill_now();  // before either generation ends
  }
  EvodProcess evod(state(), flags);
  ASSERT_TRUE(evod.start());
  const v1::Job cancelled = get(evod, cancelled_id);
  EXPECT_EQ(cancelled.state(), v1::JOB_STATE_CANCELLED) << cancelled.message();
  EXPECT_EQ(cancelled.generation(), cancelled.checkpoint_generation());
  EXPECT_EQ(static_cast<std::int64_t>(history(evod, cancelled_id).size()), cancelled.generation() + 1);
  EXPECT_TRUE(cancelled.has_finished_at());
  const v1::Job paused = get(evod, paused_id);
  EXPECT_EQ(paused.state(), v1::JOB_STATE_PAUSED) << paused.message();
  EXPECT_EQ(paused.generation(), paused.checkpoint_generation());
  // neither runs again
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_EQ(get(evod, cancelled_id).generation(), cancelled.generation());
  EXPECT_EQ(get(evod, paused_id).generation(), paused.generation());
  EXPECT_EQ(get(evod, paused_id).state(), v1::JOB_STATE_PAUSED);
}

// evod dying while a job starts, twice in a row (as a job that crashes it would make it): the third evod does not
// start the job again, it lists it FAILED. A run that reaches a checkpoint clears the count.
TEST_F(Evod, AJobWhoseRunsDieWithEvodTwiceBeforeACheckpointIsQuarantined) {
  const std::vector<std::string> flags = {"--worker-threads", "1", "--max-running-jobs", "2"};
  std::string id, survivor;
  {
    EvodProcess evod(state(), flags);
    ASSERT_TRUE(evod.start());
    survivor = submit(evod, analytic_spec("sphere", 5, 4, 100000, 1)).id();
    wait_for(evod, survivor, [](const v1::Job& j) { return j.checkpoint_generation() >= 0; });
    id = submit(evod, slow_walk_spec()).id();
    const v1::Job started = wait_for(evod, id, [](const v1::Job& j) { return j.state() == v1::JOB_STATE_RUNNING; });
    ASSERT_LT(started.generation(), 0) << "generation 0 ended before evod could be killed: make it longer";
    evod.kill_now();
  }
  {
    EvodProcess evod(state(), flags);
    ASSERT_TRUE(evod.start());
    const v1::Job restarted = wait_for(evod, id, [](const v1::Job& j) { return j.state() == v1::JOB_STATE_RUNNING; });
    ASSERT_LT(restarted.generation(), 0) << "generation 0 ended before evod could be killed: make it longer";
    evod.kill_now();
  }
  EvodProcess evod(state(), flags);
  ASSERT_TRUE(evod.start());
  const v1::Job quarantined = get(evod, id);
  EXPECT_EQ(quarantined.state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(quarantined.message().find("quarantined: evod died during each of its last 2 runs"), std::string::npos)
      << quarantined.message();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(get(evod, id).state(), v1::JOB_STATE_FAILED);  // and it stays so
  // the job beside it died with evod as often, but its first run reached a checkpoint: it is not quarantined
  EXPECT_NE(get(evod, survivor).state(), v1::JOB_STATE_FAILED);
}

v1::ListJobsResponse list(EvodProcess& evod, v1::ListJobsRequest::Archived archived) {
  v1::ListJobsRequest request;
  request.set_archived(archived);
  v1::ListJobsResponse response;
  const grpc::Status s = evod.stub().ListJobs(context_for(10).get(), request, &response);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return response;
}

std::vector<std::string> ids_of(const v1::ListJobsResponse& response) {
  std::vector<std::string> ids;
  for (const auto& job : response.jobs()) ids.push_back(job.id());
  return ids;
}

grpc::Status delete_job(EvodProcess& evod, const std::string& id, v1::Job* last) {
  v1::JobRequest request;
  request.set_id(id);
  return evod.stub().DeleteJob(context_for(10).get(), request, last);
}

std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

TEST_F(Evod, RecoveryListsAJobWithADamagedRecordOrHistoryAndSaysWhatIsLost) {
  std::string emptied, truncated, intact;
  {
    EvodProcess evod(state(), {});
    ASSERT_TRUE(evod.start());
    emptied = submit(evod, analytic_spec("sphere", 5, 4, 50, 1)).id();
    truncated = submit(evod, analytic_spec("sphere", 5, 4, 50, 2)).id();
    intact = submit(evod, analytic_spec("sphere", 5, 4, 50, 3)).id();
    for (const std::string& id : {emptied, truncated, intact})
      wait_for(evod, id, [](const v1::Job& j) { return is_final(j); });
    EXPECT_EQ(evod.stop(), 0);
  }
  const std::string jobs = state() + "/jobs/";
  ASSERT_TRUE(write_file_atomically(jobs + emptied + "/job.pb", "").is_ok());
  const std::string whole = read_file(jobs + truncated + "/history.pb").value();
  ASSERT_TRUE(write_file_atomically(jobs + truncated + "/history.pb", whole.substr(0, whole.size() / 2)).is_ok());

  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  // the emptied record: listed FAILED under its own id, saying why, and no record of a job "" appears
  const v1::Job failed = get(evod, emptied);
  EXPECT_EQ(failed.state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(failed.message().find("job.pb is not a Job record (0 bytes)"), std::string::npos) << failed.message();
  EXPECT_FALSE(std::filesystem::exists(jobs + "job.pb"));
  EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_EXCLUDED)),
            (std::vector<std::string>{emptied, truncated, intact}));
  // the truncated history: served as far as it goes, flagged, and the record says how much is left
  const v1::Job short_history = get(evod, truncated);
  EXPECT_EQ(short_history.state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(short_history.generation(), 50);
  const v1::GetHistoryResponse page = history_page(evod, truncated);
  EXPECT_TRUE(page.history_incomplete());
  EXPECT_LT(page.reports_size(), 51);
  EXPECT_NE(short_history.message().find("history.pb lost reports: " + std::to_string(page.reports_size()) +
                                         " of its 51 generations are kept"),
            std::string::npos)
      << short_history.message();
  EXPECT_FALSE(history_page(evod, intact).history_incomplete());
  EXPECT_EQ(history_page(evod, intact).reports_size(), 51);
  evod.stop();
  // both are in the log
  std::ifstream log(state() + ".log");
  bool record_logged = false, history_logged = false;
  for (std::string line; std::getline(log, line);) {
    record_logged |= line.find(emptied + ": cannot be recovered, listed FAILED") != std::string::npos;
    history_logged |= line.find(truncated + ": history.pb lost reports") != std::string::npos;
  }
  EXPECT_TRUE(record_logged);
  EXPECT_TRUE(history_logged);
}

TEST_F(Evod, DeleteRefusesALiveJobAndLeavesNothingOfAFinishedOneAcrossARestart) {
  {
    EvodProcess evod(state(), {"--worker-threads", "1"});
    ASSERT_TRUE(evod.start());
    const v1::Job running = submit(evod, long_spec());
    const v1::Job done = submit(evod, analytic_spec("sphere", 5, 4, 3, 1));
    wait_for(evod, running.id(), [](const v1::Job& j) { return j.state() == v1::JOB_STATE_RUNNING; });
    wait_for(evod, done.id(), [](const v1::Job& j) { return is_final(j); });
    ASSERT_TRUE(download(evod, done.id()).status.ok());

    // live: refused, and the job runs on untouched
    v1::Job last;
    const grpc::Status refused = delete_job(evod, running.id(), &last);
    EXPECT_EQ(refused.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_NE(refused.error_message().find("cancel it first"), std::string::npos) << refused.error_message();
    EXPECT_EQ(get(evod, running.id()).state(), v1::JOB_STATE_RUNNING);

    // finished: gone with its files, and every call that names it says NOT_FOUND
    const grpc::Status deleted = delete_job(evod, done.id(), &last);
    ASSERT_TRUE(deleted.ok()) << deleted.error_message();
    EXPECT_EQ(last.id(), done.id());
    EXPECT_EQ(last.state(), v1::JOB_STATE_SUCCEEDED);
    EXPECT_FALSE(std::filesystem::exists(state() + "/jobs/" + done.id()));
    EXPECT_TRUE(entries(state() + "/trash").empty());
    v1::JobRequest request;
    request.set_id(done.id());
    v1::Job job;
    EXPECT_EQ(evod.stub().GetJob(context_for(10).get(), request, &job).error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_EQ(delete_job(evod, done.id(), &last).error_code(), grpc::StatusCode::NOT_FOUND);
    v1::GetHistoryRequest history_request;
    history_request.set_id(done.id());
    v1::GetHistoryResponse history_response;
    EXPECT_EQ(evod.stub().GetHistory(context_for(10).get(), history_request, &history_response).error_code(),
              grpc::StatusCode::NOT_FOUND);
    EXPECT_EQ(download(evod, done.id()).status.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_EQ(watch(evod, done.id(), 0).status.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_INCLUDED)), std::vector<std::string>{running.id()});

    v1::Job cancelled;
    request.set_id(running.id());
    ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &cancelled).ok());
    wait_for(evod, running.id(), [](const v1::Job& j) { return is_final(j); });
    EXPECT_EQ(evod.stop(SIGTERM), 0);
  }
  EvodProcess evod(state(), {"--worker-threads", "1"});
  ASSERT_TRUE(evod.start());
  EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_INCLUDED)), std::vector<std::string>{"job-000001"});
  // the deleted job was the newest: its id is still never given again
  EXPECT_EQ(submit(evod, analytic_spec("sphere", 5, 4, 3, 1)).id(), "job-000003");
}

TEST_F(Evod, ADeletionThatACrashInterruptedIsFinishedAtStartAndTheJobStaysGone) {
  std::string id;
  {
    EvodProcess evod(state(), {});
    ASSERT_TRUE(evod.start());
    id = submit(evod, analytic_spec("sphere", 5, 4, 3, 1)).id();
    wait_for(evod, id, [](const v1::Job& j) { return is_final(j); });
    evod.kill_now();
  }
  // a crash right after the rename: the job's directory is in the trash, part of it removed
  std::filesystem::rename(state() + "/jobs/" + id, state() + "/trash/" + id);
  std::filesystem::remove(state() + "/trash/" + id + "/history.pb");
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  v1::JobRequest request;
  request.set_id(id);
  v1::Job job;
  EXPECT_EQ(evod.stub().GetJob(context_for(10).get(), request, &job).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_TRUE(list(evod, v1::ListJobsRequest::ARCHIVED_INCLUDED).jobs().empty());
  EXPECT_TRUE(entries(state() + "/trash").empty());
}

TEST_F(Evod, AnOpenWatchOfADeletedJobEndsWithNotFound) {
  jobs::ManagerConfig config;
  config.state_dir = state();
  auto manager = jobs::JobManager::open(config);
  ASSERT_TRUE(manager) << manager.status().message();
  auto submitted = (*manager)->submit(analytic_spec("sphere", 5, 4, 50, 1));
  ASSERT_TRUE(submitted) << submitted.status().message();
  const std::string id = submitted->id();
  for (int i = 0; i < 5000 && !is_final(*(*manager)->get(id)); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(is_final(*(*manager)->get(id)));
  auto watch = (*manager)->watch(id, 0);
  ASSERT_TRUE(watch) << watch.status().message();
  ASSERT_TRUE((*watch)->next([] {}));  // the record; the 51 reports and the final record are still to come
  ASSERT_TRUE((*manager)->remove(id));
  EXPECT_FALSE((*watch)->next([] {}));
  EXPECT_TRUE((*watch)->finished());
  EXPECT_EQ((*watch)->end_status().code(), StatusCode::kNotFound);
  EXPECT_NE((*watch)->end_status().message().find(id), std::string::npos);
}

grpc::Status archive(EvodProcess& evod, const std::string& id, bool archived, v1::Job* job) {
  v1::ArchiveJobRequest request;
  request.set_id(id);
  request.set_archived(archived);
  return evod.stub().ArchiveJob(context_for(10).get(), request, job);
}

TEST_F(Evod, AnArchivedJobKeepsWhatItHoldsIsListedOnlyOnRequestAndStaysArchivedAcrossARestart) {
  std::string live;
  std::string done;
  {
    EvodProcess evod(state(), {"--worker-threads", "1"});
    ASSERT_TRUE(evod.start());
    live = submit(evod, long_spec()).id();
    done = submit(evod, analytic_spec("sphere", 5, 4, 3, 1)).id();
    wait_for(evod, done, [](const v1::Job& j) { return is_final(j); });
    v1::Job job;
    EXPECT_EQ(archive(evod, live, true, &job).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    ASSERT_TRUE(archive(evod, done, true, &job).ok());
    EXPECT_TRUE(job.archived());
    ASSERT_TRUE(archive(evod, done, true, &job).ok());  // again: no change, no error
    EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_EXCLUDED)), std::vector<std::string>{live});
    EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_ONLY)), std::vector<std::string>{done});
    EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_INCLUDED)), (std::vector<std::string>{live, done}));
    v1::JobRequest request;
    request.set_id(live);
    ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &job).ok());
    wait_for(evod, live, [](const v1::Job& j) { return is_final(j); });
    EXPECT_EQ(evod.stop(SIGTERM), 0);
  }
  EvodProcess evod(state(), {"--worker-threads", "1"});
  ASSERT_TRUE(evod.start());
  EXPECT_TRUE(get(evod, done).archived());
  EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_ONLY)), std::vector<std::string>{done});
  // its history and champion are all there
  EXPECT_EQ(history(evod, done).size(), 4u);
  EXPECT_TRUE(download(evod, done).status.ok());
  v1::Job job;
  ASSERT_TRUE(archive(evod, done, false, &job).ok());
  EXPECT_FALSE(job.archived());
  EXPECT_EQ(ids_of(list(evod, v1::ListJobsRequest::ARCHIVED_EXCLUDED)), (std::vector<std::string>{live, done}));
  EXPECT_TRUE(list(evod, v1::ListJobsRequest::ARCHIVED_ONLY).jobs().empty());
}

grpc::Status update_labels(EvodProcess& evod, const std::string& id, const std::map<std::string, std::string>& set,
                           const std::vector<std::string>& remove, v1::Job* job) {
  v1::UpdateJobLabelsRequest request;
  request.set_id(id);
  for (const auto& [k, v] : set) (*request.mutable_set())[k] = v;
  for (const auto& k : remove) request.add_remove(k);
  return evod.stub().UpdateJobLabels(context_for(10).get(), request, job);
}

std::map<std::string, std::string> labels_of(const v1::Job& job) {
  return {job.spec().labels().begin(), job.spec().labels().end()};
}

TEST_F(Evod, LabelsChangeInAnyStateUnderTheSubmitRulesAndStayAcrossARestart) {
  std::string id;
  const std::map<std::string, std::string> wanted = {{"suite", "evod-test"}, {"team", "legs"}};
  {
    EvodProcess evod(state(), {"--worker-threads", "1"});
    ASSERT_TRUE(evod.start());
    id = submit(evod, long_spec()).id();
    wait_for(evod, id, [](const v1::Job& j) { return j.state() == v1::JOB_STATE_RUNNING; });
    v1::Job job;
    ASSERT_TRUE(update_labels(evod, id, {{"team", "arms"}, {"trial", "3"}}, {}, &job).ok());
    ASSERT_TRUE(update_labels(evod, id, {{"team", "legs"}}, {"trial", "never-there"}, &job).ok());
    EXPECT_EQ(labels_of(job), wanted);

    // what the submit rules refuse is refused, naming it, and changes nothing
    const grpc::Status bad_key = update_labels(evod, id, {{"Bad Key", "v"}}, {}, &job);
    EXPECT_EQ(bad_key.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(bad_key.error_message().find("labels key \"Bad Key\" is not valid"), std::string::npos)
        << bad_key.error_message();
    const grpc::Status long_value = update_labels(evod, id, {{"team", std::string(300, 'x')}}, {}, &job);
    EXPECT_EQ(long_value.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(long_value.error_message().find("at most 256"), std::string::npos) << long_value.error_message();
    std::map<std::string, std::string> many;
    for (int i = 0; i < 31; ++i) many["k" + std::to_string(i)] = "v";
    const grpc::Status too_many = update_labels(evod, id, many, {}, &job);
    EXPECT_EQ(too_many.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(too_many.error_message().find("labels has 33 entries: must be at most 32"), std::string::npos)
        << too_many.error_message();
    const grpc::Status both = update_labels(evod, id, {{"team", "x"}}, {"team"}, &job);
    EXPECT_EQ(both.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(both.error_message().find("\"team\" is both set and removed"), std::string::npos) << both.error_message();
    EXPECT_EQ(labels_of(get(evod, id)), wanted);

    // the list filters by the new labels
    v1::ListJobsRequest by_team;
    (*by_team.mutable_labels())["team"] = "legs";
    v1::ListJobsResponse page;
    ASSERT_TRUE(evod.stub().ListJobs(context_for(10).get(), by_team, &page).ok());
    EXPECT_EQ(ids_of(page), std::vector<std::string>{id});
    evod.kill_now();  // the record on disk has them already
  }
  EvodProcess evod(state(), {"--worker-threads", "1"});
  ASSERT_TRUE(evod.start());
  EXPECT_EQ(labels_of(get(evod, id)), wanted);
  v1::JobRequest request;
  request.set_id(id);
  v1::Job job;
  ASSERT_TRUE(evod.stub().CancelJob(context_for(10).get(), request, &job).ok());
  wait_for(evod, id, [](const v1::Job& j) { return is_final(j); });
  ASSERT_TRUE(update_labels(evod, id, {}, {"team"}, &job).ok());  // a finished job's too
  EXPECT_EQ(labels_of(job), (std::map<std::string, std::string>{{"suite", "evod-test"}}));
}

// Runs a small robot job to its end; its champion must replay to its recorded fitness.
// The CPU backend on every machine (sim_cuda_test covers robot jobs on CUDA).
void run_robot_job(EvodProcess& evod, v1::JobSpec spec, int episodes_per_generation) {
  spec.set_backend("cpu");
  const v1::Job job = submit(evod, spec);
  const Watched all = watch(evod, job.id(), 0);
  EXPECT_TRUE(all.status.ok()) << all.status.error_message();
  EXPECT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED) << all.records.back().message();
  EXPECT_EQ(all.records.back().backend(), "cpu");
  EXPECT_EQ(all.records.back().controllers(), "cpu");  // placement auto on the CPU backend
  EXPECT_EQ(all.reports.size(), static_cast<std::size_t>(spec.budget().generations() + 1));
  for (const auto& r : all.reports) {
    EXPECT_EQ(r.episodes(), episodes_per_generation) << "generation " << r.generation();
    // at least one step an episode, at most its time limit of 5 ms steps
    EXPECT_GE(r.physics_steps(), episodes_per_generation) << "generation " << r.generation();
    EXPECT_LE(r.physics_steps(), episodes_per_generation * std::llround(spec.walk().seconds() / 0.005))
        << "generation " << r.generation();
    EXPECT_GT(r.physics_seconds(), 0.0);
  }
  const Download d = download(evod, job.id());
  EXPECT_TRUE(d.status.ok()) << d.status.error_message();
  const auto champion = parse_champion(d.bytes, "download");
  EXPECT_TRUE(champion) << champion.status().message();
  if (!champion) return;
  EXPECT_NE(d.bytes.find("\"controller\""), std::string::npos);  // the file says what the genome is
  const auto replayed = replay_champion(*champion);
  EXPECT_TRUE(replayed) << replayed.status().message();
  if (replayed) {
    EXPECT_TRUE(replayed->identical);
    EXPECT_TRUE(same_bits(replayed->fitness, all.records.back().best_fitness()));
  }
}

TEST_F(Evod, WalkJobReportsItsEpisodesAndItsChampionReplaysToItsFitness) {
  EvodProcess evod(state(), {"--worker-threads", "2"});
  ASSERT_TRUE(evod.start());
  v1::JobSpec spec;
  spec.set_task("walk");
  spec.mutable_walk()->set_robot("humanoid");
  spec.mutable_walk()->set_hidden(4);
  spec.mutable_walk()->set_seconds(0.5f);
  spec.mutable_es()->set_population(4);
  spec.mutable_budget()->set_generations(2);
  run_robot_job(evod, spec, 4);  // mu at generation 0, lambda = mu after
}

TEST_F(Evod, GoalJobRunsEveryTrialAndItsChampionReplaysToItsFitness) {
  EvodProcess evod(state(), {"--worker-threads", "2"});
  ASSERT_TRUE(evod.start());
  v1::JobSpec spec;
  spec.set_task("goal");
  spec.mutable_walk()->set_robot("quadruped");
  spec.mutable_walk()->set_hidden(3);
  spec.mutable_walk()->set_seconds(0.4f);
  spec.mutable_goal()->set_trials(3);
  spec.mutable_es()->set_population(4);
  spec.mutable_budget()->set_generations(2);
  run_robot_job(evod, spec, 4 * 3);
}

// A walk job that normalises its observations, stopped mid-run and resumed, serves the history and champion of
// the same job run straight through: the running input statistics and the champion's normalisation live in the
// checkpoint, so the generations after the restart see the inputs scaled as they would have been.
TEST_F(Evod, NormalisingWalkJobResumesWithItsInputStatistics) {
  v1::JobSpec spec;
  spec.set_task("walk");
  spec.set_backend("cpu");
  spec.set_seed(5);
  spec.mutable_walk()->set_robot("quadruped");
  spec.mutable_walk()->set_hidden(3);
  spec.mutable_walk()->set_seconds(1.0f);
  spec.mutable_walk()->set_normalize_observations(true);
  spec.mutable_es()->set_strategy("openai-es");
  spec.mutable_es()->set_population(8);
  spec.mutable_budget()->set_generations(60);
  const std::vector<std::string> flags = {"--checkpoint-every", "2", "--checkpoint-seconds", "0",
                                          "--worker-threads",   "2"};
  std::string straight_id;
  std::vector<v1::GenerationReport> straight;
  Download straight_champion;
  {
    EvodProcess evod(state() + "-straight", flags);
    ASSERT_TRUE(evod.start());
    straight_id = submit(evod, spec).id();
    const Watched all = watch(evod, straight_id, 0);
    ASSERT_TRUE(all.status.ok()) << all.status.error_message();
    ASSERT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED) << all.records.back().message();
    straight = all.reports;
    straight_champion = download(evod, straight_id);
  }
  std::string id;
  {
    EvodProcess evod(state(), flags);
    ASSERT_TRUE(evod.start());
    id = submit(evod, spec).id();
    const v1::Job running = wait_for(evod, id, [](const v1::Job& j) { return j.generation() >= 5; });
    ASSERT_FALSE(is_final(running)) << "the job ended before it could be stopped: make it longer";
    EXPECT_EQ(evod.stop(SIGTERM), 0);
  }
  EvodProcess evod(state(), flags);
  ASSERT_TRUE(evod.start());
  const Watched all = watch(evod, id, 0);
  ASSERT_TRUE(all.status.ok()) << all.status.error_message();
  ASSERT_EQ(all.records.back().state(), v1::JOB_STATE_SUCCEEDED) << all.records.back().message();
  ASSERT_EQ(all.reports.size(), straight.size());
  for (std::size_t g = 0; g < straight.size(); ++g) {
    const v1::GenerationReport& a = all.reports[g];
    const v1::GenerationReport& b = straight[g];
    EXPECT_TRUE(a.generation() == b.generation() && same_bits(a.max(), b.max()) && same_bits(a.mean(), b.mean()) &&
                same_bits(a.center_fitness(), b.center_fitness()) && a.physics_steps() == b.physics_steps() &&
                a.falls() == b.falls())
        << "generation " << g << ": resumed max " << a.max() << " mean " << a.mean() << ", straight max " << b.max()
        << " mean " << b.mean();
  }
  const auto resumed = parse_champion(download(evod, id).bytes, "resumed");
  const auto reference = parse_champion(straight_champion.bytes, "straight");
  ASSERT_TRUE(resumed && reference);
  EXPECT_TRUE(same_bits(resumed->fitness, reference->fitness));
  EXPECT_EQ(resumed->generation, reference->generation);
  EXPECT_EQ(resumed->genes, reference->genes);
  ASSERT_FALSE(reference->norm.mean.empty());
  EXPECT_EQ(resumed->norm.mean, reference->norm.mean);
  EXPECT_EQ(resumed->norm.scale, reference->norm.scale);
  const auto replayed = replay_champion(*resumed);
  ASSERT_TRUE(replayed) << replayed.status().message();
  EXPECT_TRUE(replayed->identical);
}

// bytes of a ByteBuffer
std::string bytes_of(grpc::ByteBuffer& buffer) {
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (!buffer.Dump(&slices).ok()) return bytes;
  for (const auto& slice : slices) bytes += std::string(reinterpret_cast<const char*>(slice.begin()), slice.size());
  return bytes;
}

TEST_F(Evod, AnswersTheStandardHealthCheck) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  // grpc.health.v1.Health/Check with an empty HealthCheckRequest; SERVING is field 1 = 1
  auto channel = grpc::CreateChannel(evod.address(), grpc::InsecureChannelCredentials());
  grpc::GenericStub generic(channel);
  grpc::ByteBuffer request, response;
  grpc::Slice empty("");
  request = grpc::ByteBuffer(&empty, 1);
  auto context = context_for(10);
  std::mutex mu;
  std::condition_variable cv;
  bool done = false;
  grpc::Status status;
  generic.UnaryCall(context.get(), "/grpc.health.v1.Health/Check", grpc::StubOptions(), &request, &response,
                    [&](grpc::Status s) {
                      std::lock_guard lock(mu);
                      status = s;
                      done = true;
                      cv.notify_all();
                    });
  std::unique_lock lock(mu);
  cv.wait(lock, [&] { return done; });
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(bytes_of(response), std::string("\x08\x01", 2));
}

// One request and its first answer on the reflection stream, as raw protobuf bytes.
class ReflectionCall final : public grpc::ClientBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer> {
 public:
  ReflectionCall(grpc::GenericStub& stub, grpc::ClientContext* context, const std::string& request) {
    grpc::Slice slice(request);
    request_ = grpc::ByteBuffer(&slice, 1);
    stub.PrepareBidiStreamingCall(context, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
                                  grpc::StubOptions(), this);
    StartWrite(&request_);
    StartRead(&response_);
    StartCall();
  }
  void OnWriteDone(bool) override { StartWritesDone(); }
  void OnReadDone(bool ok) override {
    if (ok) answer_ = bytes_of(response_);
  }
  void OnDone(const grpc::Status& s) override {
    std::lock_guard lock(mu_);
    status_ = s;
    done_ = true;
    cv_.notify_all();
  }
  // waits for the end of the call
  std::pair<grpc::Status, std::string> result() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return done_; });
    return {status_, answer_};
  }

 private:
  grpc::ByteBuffer request_, response_;
  std::string answer_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  grpc::Status status_;
};

TEST_F(Evod, ListsItsServicesThroughServerReflection) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  auto channel = grpc::CreateChannel(evod.address(), grpc::InsecureChannelCredentials());
  grpc::GenericStub generic(channel);
  auto context = context_for(10);
  // ServerReflectionRequest{list_services: ""}: field 7, length-delimited, empty
  ReflectionCall call(generic, context.get(), std::string("\x3a\x00", 2));
  const auto [status, answer] = call.result();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_NE(answer.find("evo.v1.Evo"), std::string::npos);
  EXPECT_NE(answer.find("grpc.health.v1.Health"), std::string::npos);
}

struct BadField {
  const char* name;
  void (*change)(v1::JobSpec&);
  const char* field;  // the message names it
  const char* limit;  // and the limit
};

// makes the spec a robot task's, which has no dimensions (its genome is the controller's)
void robot_task(v1::JobSpec& s, const char* task) {
  s.set_task(task);
  s.clear_dimensions();
}

TEST_F(Evod, RefusesEveryInvalidFieldNamingItAndWritesNothing) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  const BadField cases[] = {
      {"population", [](v1::JobSpec& s) { s.mutable_es()->set_population(1); }, "es.population = 1", "[2, 16777216]"},
      {"offspring", [](v1::JobSpec& s) { s.mutable_es()->set_offspring(-2); }, "es.offspring = -2",
       "[0, 16777216] (0: the population size)"},
      {"crossover", [](v1::JobSpec& s) { s.mutable_es()->set_crossover_rate(1.5f); }, "es.crossover_rate = 1.5",
       "[0, 1]"},
      {"mutation", [](v1::JobSpec& s) { s.mutable_es()->set_mutation_rate(-0.5f); }, "es.mutation_rate = -0.5",
       "[0, 1]"},
      {"sigma", [](v1::JobSpec& s) { s.mutable_es()->set_mutation_sigma(NAN); }, "es.mutation_sigma = nan", "finite"},
      {"elite", [](v1::JobSpec& s) { s.mutable_es()->set_elite_fraction(2.0f); }, "es.elite_fraction = 2", "[0, 1]"},
      {"shaping", [](v1::JobSpec& s) { s.mutable_es()->set_shaping("tournament"); }, "es.shaping = \"tournament\"",
       "minmax, rank"},
      {"task", [](v1::JobSpec& s) { s.set_task("griewank"); }, "task = \"griewank\"", "sphere, rastrigin"},
      {"dimensions", [](v1::JobSpec& s) { s.set_dimensions(0); }, "dimensions = 0", "[1, 268435456]"},
      {"lower", [](v1::JobSpec& s) { s.set_lower(NAN); }, "lower = nan", "finite"},
      {"bounds", [](v1::JobSpec& s) { s.set_lower(2.0f), s.set_upper(1.0f); }, "lower = 2", "below upper = 1"},
      {"init", [](v1::JobSpec& s) { s.set_init("cauchy"); }, "init = \"cauchy\"", "uniform, normal"},
      {"init_sigma", [](v1::JobSpec& s) { s.set_init_sigma(0.0f); }, "init_sigma = 0", "(0, 1e18]"},
      {"generations", [](v1::JobSpec& s) { s.mutable_budget()->set_generations(0); }, "budget.generations = 0",
       "[1, 2147483647]"},
      {"target", [](v1::JobSpec& s) { s.mutable_budget()->set_target_fitness(INFINITY); },
       "budget.target_fitness = inf", "finite"},
      {"max_seconds", [](v1::JobSpec& s) { s.mutable_budget()->set_max_seconds(-1.0); }, "budget.max_seconds = -1",
       "(0, 1e9]"},
      {"backend", [](v1::JobSpec& s) { s.set_backend("tpu"); }, "backend = \"tpu\"", "auto, cpu, cuda"},
      {"threads", [](v1::JobSpec& s) { s.set_threads(5000); }, "threads = 5000", "[0, 1024]"},
      {"name", [](v1::JobSpec& s) { s.set_name(std::string(200, 'x')); }, "name has 200 bytes", "at most 128"},
      {"label", [](v1::JobSpec& s) { (*s.mutable_labels())["Bad Key"] = "v"; }, "labels key \"Bad Key\"", "a-z"},
      {"robot", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_robot("/etc/passwd"); },
       "walk.robot = \"/etc/passwd\"", "walk.robot_file"},
      {"robot_file", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_robot_file("body torso\n"); },
       "walk.robot_file:", ""},
      {"hidden", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_hidden(0); }, "walk.hidden = 0",
       "[1, 8192]"},
      {"episode", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_seconds(-1.0f); },
       "walk.seconds = -1", "(0, 3600]"},
      {"control", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_control_every(0); },
       "walk.control_every = 0", "[1, 1000]"},
      {"fall", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_fall_height_fraction(1.0f); },
       "walk.fall_height_fraction = 1", "[0, 1)"},
      {"placement", [](v1::JobSpec& s) { robot_task(s, "walk"), s.mutable_walk()->set_placement("fpga"); },
       "walk.placement = \"fpga\"", "auto, cpu, gpu"},
      {"goal_trials", [](v1::JobSpec& s) { robot_task(s, "goal"), s.mutable_goal()->set_trials(65); },
       "goal.trials = 65", "[1, 64]"},
  };
  for (const BadField& c : cases) {
    v1::JobSpec spec = analytic_spec("sphere", 4, 4, 2, 1);
    c.change(spec);
    v1::Job job;
    const grpc::Status s = evod.stub().SubmitJob(context_for(10).get(), spec, &job);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << c.name << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.field), std::string::npos) << c.name << ": " << s.error_message();
    EXPECT_NE(s.error_message().find(c.limit), std::string::npos) << c.name << ": " << s.error_message();
  }
  // what this server cannot run is refused as a precondition, not as a bad value
  v1::JobSpec gpu_controllers = analytic_spec("sphere", 4, 4, 2, 1);
  robot_task(gpu_controllers, "walk");
  gpu_controllers.set_backend("cpu");
  gpu_controllers.mutable_walk()->set_placement("gpu");
  v1::Job refused;
  const grpc::Status s = evod.stub().SubmitJob(context_for(10).get(), gpu_controllers, &refused);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << s.error_message();
  EXPECT_NE(s.error_message().find("walk.placement = \"gpu\""), std::string::npos) << s.error_message();

  // nothing was written for any of them
  EXPECT_TRUE(std::filesystem::is_empty(state() + "/jobs"));
  v1::ListJobsResponse page;
  ASSERT_TRUE(evod.stub().ListJobs(context_for(10).get(), {}, &page).ok());
  EXPECT_EQ(page.jobs_size(), 0);

  // an id that cannot be one is a bad argument; unknown ids are NOT_FOUND everywhere
  v1::JobRequest empty;
  v1::Job none;
  const grpc::Status no_id = evod.stub().GetJob(context_for(10).get(), empty, &none);
  EXPECT_EQ(no_id.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(no_id.error_message().find("id has 0 bytes"), std::string::npos) << no_id.error_message();
  v1::JobRequest unknown;
  unknown.set_id("job-424242");
  v1::Job job;
  EXPECT_EQ(evod.stub().GetJob(context_for(10).get(), unknown, &job).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(evod.stub().CancelJob(context_for(10).get(), unknown, &job).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(evod.stub().PauseJob(context_for(10).get(), unknown, &job).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(evod.stub().ResumeJob(context_for(10).get(), unknown, &job).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(watch(evod, "job-424242", 0).status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(download(evod, "job-424242").status.error_code(), grpc::StatusCode::NOT_FOUND);
  v1::GetHistoryRequest h;
  h.set_id("job-424242");
  v1::GetHistoryResponse hr;
  EXPECT_EQ(evod.stub().GetHistory(context_for(10).get(), h, &hr).error_code(), grpc::StatusCode::NOT_FOUND);

  v1::ServerInfo info;
  ASSERT_TRUE(evod.stub().GetServerInfo(context_for(10).get(), {}, &info).ok());
  EXPECT_EQ(info.version(), evo_version());
  EXPECT_EQ(info.jobs_total(), 0);
}

}  // namespace
}  // namespace evo
