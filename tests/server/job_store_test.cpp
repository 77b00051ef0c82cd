// The state directory after a crash: recovery keeps exactly what the checkpoint vouches for.
#include "jobs/job_store.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "es/engine.hpp"
#include "evo/atomic_file.hpp"
#include "evo/job_spec.hpp"
#include "temp_dir.hpp"

namespace evo::store {
namespace {

using evo::testing::TempDir;
namespace fs = std::filesystem;

v1::GenerationReport report(std::int64_t g) {
  v1::GenerationReport r;
  r.set_generation(g);
  r.set_evaluations(10 * (g + 1));
  r.set_max(static_cast<float>(g));
  return r;
}

// A live job with `generations` reports appended, checkpointed after generation `checkpoint_at`,
// and a champion file at each of `champions`.
std::string live_job(JobStore& store, int generations, std::int64_t checkpoint_at,
                     const std::vector<std::int64_t>& champions) {
  v1::Job job;
  job.set_id(store.next_id());
  job.set_state(v1::JOB_STATE_RUNNING);
  EXPECT_TRUE(store.create(job).is_ok());
  v1::JobSpec spec;
  spec.set_dimensions(5);
  spec.mutable_es()->set_population(4);
  auto engine = es::make_cpu_engine(*compile_job(spec), nullptr);
  EXPECT_TRUE(engine);
  (*engine)->start().value();
  for (std::int64_t g = 1; g <= checkpoint_at; ++g) (*engine)->step().value();
  for (int g = 0; g < generations; ++g) {
    EXPECT_TRUE(store.append_report(job.id(), report(g)).is_ok());
    if (g == checkpoint_at) {
      EXPECT_TRUE(store.save_checkpoint(job.id(), *(*engine)->snapshot()).is_ok());
    }
  }
  for (std::int64_t g : champions) EXPECT_TRUE(store.save_champion(job.id(), g, "{}").is_ok());
  return job.id();
}

TEST(JobStore, RecoveryCutsALiveJobBackToItsCheckpoint) {
  TempDir dir;
  auto store = JobStore::open(dir.path());
  ASSERT_TRUE(store) << store.status().message();
  const std::string id = live_job(**store, 12, 5, {0, 5, 9});
  // a crash mid-append leaves a torn last frame
  {
    std::ofstream history(dir.file("jobs/" + id + "/history.pb"), std::ios::app | std::ios::binary);
    history << std::string("\x40\x00\x00\x00\x08", 5);
  }
  auto reopened = JobStore::open(dir.path());
  ASSERT_TRUE(reopened);
  auto jobs = (*reopened)->recover();
  ASSERT_TRUE(jobs) << jobs.status().message();
  ASSERT_EQ(jobs->size(), 1u);
  const StoredJob& job = (*jobs)[0];
  EXPECT_EQ(job.checkpoint_generation, 5);
  ASSERT_EQ(job.history.size(), 6u);  // generations 0..5, the rest is recomputed
  for (std::size_t g = 0; g < job.history.size(); ++g) EXPECT_EQ(job.history[g].generation(), g);
  // champions after the checkpoint are gone, the others stay
  auto latest = (*reopened)->load_champion(id, std::nullopt);
  ASSERT_TRUE(latest);
  EXPECT_EQ(latest->first, 5);
  const auto first = (*reopened)->load_champion(id, 0);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->first, 0);  // kept
  const auto as_of_9 = (*reopened)->load_champion(id, 9);
  ASSERT_TRUE(as_of_9);
  EXPECT_EQ(as_of_9->first, 5);  // generation 9's file is gone
  // and the cut is durable: a second recovery finds the same
  auto again = JobStore::open(dir.path()).value()->recover();
  ASSERT_TRUE(again);
  ASSERT_EQ(again->size(), 1u);
  EXPECT_EQ((*again)[0].history.size(), 6u);
}

TEST(JobStore, RecoverySkipsWhatIsNotAnAcceptedJobsFile) {
  TempDir dir;
  auto store = JobStore::open(dir.path());
  ASSERT_TRUE(store);
  const std::string id = live_job(**store, 3, 2, {2});
  // a submission that crashed before its record was written, and a stray file among champions
  fs::create_directories(dir.file("jobs/job-000007/champions"));
  ASSERT_TRUE(write_file_atomically(dir.file("jobs/" + id + "/champions/abcdefghijkl.json"), "x").is_ok());
  auto reopened = JobStore::open(dir.path());
  ASSERT_TRUE(reopened);
  auto jobs = (*reopened)->recover();
  ASSERT_TRUE(jobs) << jobs.status().message();
  ASSERT_EQ(jobs->size(), 1u);
  EXPECT_EQ((*jobs)[0].job.id(), id);
  EXPECT_FALSE(fs::exists(dir.file("jobs/job-000007")));
  auto champion = (*reopened)->load_champion(id, std::nullopt);
  ASSERT_TRUE(champion);
  EXPECT_EQ(champion->first, 2);
  // ids go on after the highest ever used, in the order of their numbers
  EXPECT_EQ((*reopened)->next_id(), "job-000008");
  EXPECT_TRUE(IdOrder{}("job-999999", "job-1000000"));
  EXPECT_FALSE(IdOrder{}("job-1000000", "job-999999"));
}

TEST(JobStore, AJobWithoutAUsableCheckpointStartsAgainWithAnEmptyHistory) {
  TempDir dir;
  auto store = JobStore::open(dir.path());
  ASSERT_TRUE(store);
  const std::string id = live_job(**store, 4, 2, {0, 2});
  // one flipped byte: the checksum refuses the checkpoint
  const std::string path = dir.file("jobs/" + id + "/checkpoint.bin");
  std::string bytes = read_file(path).value();
  bytes[bytes.size() / 2] ^= 0x01;
  ASSERT_TRUE(write_file_atomically(path, bytes).is_ok());
  auto jobs = JobStore::open(dir.path()).value()->recover();
  ASSERT_TRUE(jobs) << jobs.status().message();
  ASSERT_EQ(jobs->size(), 1u);
  EXPECT_EQ((*jobs)[0].checkpoint_generation, -1);
  EXPECT_TRUE((*jobs)[0].history.empty());
  EXPECT_EQ((*jobs)[0].job.state(), v1::JOB_STATE_RUNNING);  // still live: evod queues it again
}

TEST(JobStore, ADamagedRecordIsListedFailedUnderItsDirectorysIdWithNothingMadeUp) {
  TempDir dir;
  auto store = JobStore::open(dir.path());
  ASSERT_TRUE(store);
  const std::string empty = live_job(**store, 3, 2, {2});
  const std::string other = live_job(**store, 3, 2, {2});
  const std::string intact = live_job(**store, 3, 2, {2});
  // a zero-length record (it parses as a Job of nothing), and one holding another job's id
  ASSERT_TRUE(write_file_atomically(dir.file("jobs/" + empty + "/job.pb"), "").is_ok());
  v1::Job stranger;
  stranger.set_id(intact);
  stranger.set_state(v1::JOB_STATE_RUNNING);
  stranger.mutable_spec()->set_dimensions(9);
  ASSERT_TRUE(write_file_atomically(dir.file("jobs/" + other + "/job.pb"), stranger.SerializeAsString()).is_ok());
  auto jobs = JobStore::open(dir.path()).value()->recover();
  ASSERT_TRUE(jobs) << jobs.status().message();
  ASSERT_EQ(jobs->size(), 3u);
  const v1::Job& a = (*jobs)[0].job;
  EXPECT_EQ(a.id(), empty);
  EXPECT_EQ(a.state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(a.message().find(empty + "/job.pb is not a Job record (0 bytes)"), std::string::npos) << a.message();
  const v1::Job& b = (*jobs)[1].job;
  EXPECT_EQ(b.id(), other);
  EXPECT_EQ(b.state(), v1::JOB_STATE_FAILED);
  EXPECT_NE(b.message().find("is the record of \"" + intact + "\", not of " + other), std::string::npos) << b.message();
  EXPECT_FALSE(b.has_spec());  // not the other job's spec
  EXPECT_EQ((*jobs)[2].job.id(), intact);
  EXPECT_EQ((*jobs)[2].job.state(), v1::JOB_STATE_RUNNING);
}

// a short write (here: the process's file size limit) is reported with why it stopped, not as
// "Success", and leaves no part of a frame at the end of the history
TEST(JobStore, AShortAppendSaysWhyAndLeavesTheHistoryAsItWas) {
  TempDir dir;
  auto store = JobStore::open(dir.path());
  ASSERT_TRUE(store) << store.status().message();
  v1::Job job;
  job.set_id((*store)->next_id());
  job.set_state(v1::JOB_STATE_RUNNING);
  ASSERT_TRUE((*store)->create(job).is_ok());
  ASSERT_TRUE((*store)->append_report(job.id(), report(0)).is_ok());
  const std::string history = dir.file("jobs/" + job.id() + "/history.pb");
  const std::uintmax_t before = fs::file_size(history);

  // room for 3 more bytes of the next frame; SIGXFSZ ignored, so that write() fails with EFBIG
  rlimit old_limit{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  rlimit small = old_limit;
  small.rlim_cur = static_cast<rlim_t>(before + 3);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  const Status s = (*store)->append_report(job.id(), report(1));
  ::setrlimit(RLIMIT_FSIZE, &old_limit);
  std::signal(SIGXFSZ, old_handler);

  ASSERT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find(history), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(std::strerror(EFBIG)), std::string::npos) << s.message();
  EXPECT_EQ(s.message().find("Success"), std::string::npos) << s.message();
  EXPECT_EQ(fs::file_size(history), before);
}

}  // namespace
}  // namespace evo::store
