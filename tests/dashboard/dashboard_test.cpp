// The dashboard's bridge from gRPC to server-sent events, against a real evod: one WatchJob per job whatever
// the number of readers, every report once and in order to the job's end, a browser that goes away, evod
// restarting underneath, evod gone for good; and the HTTP API's answers and errors.
#include <httplib.h>

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "dashboard/feeds.hpp"
#include "dashboard/page.hpp"
#include "dashboard/server.hpp"
#include "server/evod_process.hpp"
#include "temp_dir.hpp"

namespace evo::dashboard {
namespace {

using evo::testing::EvodProcess;
using evo::testing::TempDir;
using nlohmann::json;
using namespace std::chrono_literals;

// A job of microseconds a generation.
v1::JobSpec sphere_job(std::int64_t generations) {
  v1::JobSpec s;
  s.set_name("dashboard test");
  s.set_task("sphere");
  s.set_dimensions(30);
  s.mutable_es()->set_population(20);
  s.mutable_budget()->set_generations(generations);
  s.set_backend("cpu");
  s.set_seed(7);
  return s;
}

// A job of milliseconds a generation, long enough to be running when evod goes: small quadrupeds, 1 s episodes.
v1::JobSpec walk_job(std::int64_t generations) {
  v1::JobSpec s;
  s.set_name("dashboard walk test");
  s.set_task("walk");
  s.mutable_walk()->set_robot("quadruped");
  s.mutable_walk()->set_hidden(4);
  s.mutable_walk()->set_seconds(1);
  s.mutable_es()->set_strategy("openai-es");
  s.mutable_es()->set_population(8);
  s.mutable_budget()->set_generations(generations);
  s.set_backend("cpu");
  s.set_threads(1);
  s.set_seed(7);
  return s;
}

std::string submit(const std::string& address, const v1::JobSpec& spec) {
  client::Client c = client::connect(address);
  v1::Job job;
  const grpc::Status s = c.submit_job(spec, &job);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return job.id();
}

// Every event of a log until it ends (or `limit` passes).
std::vector<Event> read_to_end(const EventLog& log, std::chrono::seconds limit = 60s) {
  std::vector<Event> events;
  const auto deadline = std::chrono::steady_clock::now() + limit;
  std::int64_t last = -1;
  while (std::chrono::steady_clock::now() < deadline) {
    std::vector<Event> more;
    if (log.wait_after(last, 200ms, &more) == EventLog::Wait::kEnded) break;
    for (Event& e : more) {
      last = e.id;
      events.push_back(std::move(e));
    }
  }
  return events;
}

// The generations of the "report" events, in order.
std::vector<std::int64_t> generations(const std::vector<Event>& events) {
  std::vector<std::int64_t> g;
  for (const Event& e : events)
    if (e.name == "report") g.push_back(std::stoll(json::parse(e.data)["generation"].get<std::string>()));
  return g;
}

// The reports of a job with a budget of n generations: generation 0 (the initial population's), 1, ..., n.
std::vector<std::int64_t> reports_of(std::int64_t n) {
  std::vector<std::int64_t> g(static_cast<std::size_t>(n + 1));
  for (std::int64_t i = 0; i <= n; ++i) g[static_cast<std::size_t>(i)] = i;
  return g;
}

TEST(EventLog, ReadersGetWhatCameAfterTheirLastEventAndLearnTheEnd) {
  EventLog log;
  log.append("a", "1");
  log.append("b", "2");
  std::vector<Event> got;
  EXPECT_EQ(log.wait_after(-1, 0ms, &got), EventLog::Wait::kEvents);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[1].id, 1);
  EXPECT_EQ(got[1].name, "b");
  got.clear();
  EXPECT_EQ(log.wait_after(1, 10ms, &got), EventLog::Wait::kTimeout);
  std::thread later([&] {
    std::this_thread::sleep_for(50ms);
    log.close("end", "{}");
  });
  EXPECT_EQ(log.wait_after(1, 5000ms, &got), EventLog::Wait::kEvents);  // woken by the close
  later.join();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].name, "end");
  EXPECT_EQ(log.wait_after(2, 0ms, &got), EventLog::Wait::kEnded);
  log.append("c", "3");  // after the end: ignored
  EXPECT_EQ(log.size(), 3);
  EXPECT_EQ(sse_text(got[0]), "id: 2\nevent: end\ndata: {}\n\n");
}

TEST(EventLog, KeepingTheLatestOnlyGivesALateReaderTheLatest) {
  EventLog log(1);
  for (int i = 0; i < 5; ++i) log.append("jobs", std::to_string(i));
  std::vector<Event> got;
  EXPECT_EQ(log.wait_after(-1, 0ms, &got), EventLog::Wait::kEvents);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 4);
  EXPECT_EQ(got[0].data, "4");
}

// Feeds whose watches reconnect `attempts` times, waiting from `first` up to `most` between tries.
FeedOptions retrying(int attempts, std::chrono::milliseconds first, std::chrono::milliseconds most) {
  FeedOptions options;
  options.retry.attempts = attempts;
  options.retry.first_delay = first;
  options.retry.max_delay = most;
  return options;
}

class DashboardFeeds : public ::testing::Test {
 protected:
  std::string state() const { return dir_.path() + "/state"; }
  TempDir dir_;
};

TEST_F(DashboardFeeds, OneWatchServesEveryReaderEveryReportOnceInOrderToTheEnd) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  const std::string id = submit(evod.address(), sphere_job(300));
  const std::string address = evod.address();
  JobFeeds feeds([address] { return client::connect(address); }, FeedOptions{});
  auto a = feeds.job(id);
  auto b = feeds.job(id);
  EXPECT_EQ(a.get(), b.get());
  const std::vector<Event> read_a = read_to_end(a->log());
  const std::vector<Event> read_b = read_to_end(b->log());
  EXPECT_EQ(feeds.watches_started(), 1);
  ASSERT_FALSE(read_a.empty());
  EXPECT_EQ(read_a.front().name, "job");
  EXPECT_EQ(read_a.back().name, "end");
  EXPECT_EQ(generations(read_a), reports_of(300));
  EXPECT_EQ(generations(read_b), reports_of(300));
  // the last record before the end says the job succeeded
  const auto last_job = std::find_if(read_a.rbegin(), read_a.rend(), [](const Event& e) { return e.name == "job"; });
  ASSERT_NE(last_job, read_a.rend());
  EXPECT_EQ(json::parse(last_job->data)["state"], "JOB_STATE_SUCCEEDED");
  // a feed that ended with its job stays for later readers: no new watch
  EXPECT_EQ(feeds.job(id).get(), a.get());
  EXPECT_EQ(feeds.watches_started(), 1);
}

TEST_F(DashboardFeeds, EvodRestartingUnderneathLosesNoReport) {
  const int port = evo::testing::free_port();
  const std::string address = "127.0.0.1:" + std::to_string(port);
  auto evod = std::make_unique<EvodProcess>(state(), std::vector<std::string>{"--checkpoint-every", "5",
                                                                               "--checkpoint-seconds", "0"},
                                            address);
  ASSERT_TRUE(evod->start());
  // long enough to be running when evod goes: a few seconds on one core
  const std::string id = submit(address, walk_job(150));
  JobFeeds feeds([address] { return client::connect(address); }, retrying(40, 100ms, 500ms));
  auto feed = feeds.job(id);
  // kill -9 after some generations, then start evod again on the same address and state
  std::vector<Event> seen;
  while (generations(seen).size() < 20) {
    std::vector<Event> more;
    feed->log().wait_after(seen.empty() ? -1 : seen.back().id, 200ms, &more);
    seen.insert(seen.end(), more.begin(), more.end());
  }
  evod->kill_now();
  std::this_thread::sleep_for(300ms);
  ASSERT_FALSE(feed->log().closed()) << "the feed ended while evod was away";  // it waits to reconnect
  evod = std::make_unique<EvodProcess>(state(), std::vector<std::string>{}, address);
  ASSERT_TRUE(evod->start());
  const std::vector<Event> all = read_to_end(feed->log(), 120s);
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().name, "end") << all.back().data;
  EXPECT_EQ(generations(all), reports_of(150));
  EXPECT_EQ(feeds.watches_started(), 1);
}

TEST_F(DashboardFeeds, EvodGoneForGoodEndsTheFeedWithAFailureAndTheNextReaderStartsAgain) {
  auto evod = std::make_unique<EvodProcess>(state(), std::vector<std::string>{});
  ASSERT_TRUE(evod->start());
  const std::string address = evod->address();
  const std::string id = submit(address, walk_job(100000));
  JobFeeds feeds([address] { return client::connect(address); }, retrying(2, 50ms, 50ms));
  auto feed = feeds.job(id);
  std::vector<Event> got;
  ASSERT_EQ(feed->log().wait_after(-1, 10000ms, &got), EventLog::Wait::kEvents);
  evod->kill_now();
  const std::vector<Event> all = read_to_end(feed->log(), 60s);
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().name, "failure");
  EXPECT_EQ(json::parse(all.back().data)["code"], "UNAVAILABLE") << all.back().data;
  EXPECT_NE(feeds.job(id).get(), feed.get());
  EXPECT_EQ(feeds.watches_started(), 2);
}

TEST_F(DashboardFeeds, AJobThatDoesNotExistEndsItsFeedWithNotFound) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  const std::string address = evod.address();
  JobFeeds feeds([address] { return client::connect(address); }, FeedOptions{});
  const std::vector<Event> all = read_to_end(feeds.job("job-999999")->log());
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].name, "failure");
  EXPECT_EQ(json::parse(all[0].data)["code"], "NOT_FOUND");
}

TEST_F(DashboardFeeds, AJobDeletedAfterItsFeedEndedIsNotFoundOnceTheListHasLostIt) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  const std::string address = evod.address();
  const std::string id = submit(address, sphere_job(5));
  FeedOptions options;
  options.list_interval = 50ms;
  JobFeeds feeds([address] { return client::connect(address); }, options);
  const auto ended = feeds.job(id);
  const std::vector<Event> before = read_to_end(ended->log());
  ASSERT_FALSE(before.empty());
  ASSERT_EQ(before.back().name, "end");
  client::Client c = client::connect(address);
  v1::Job last;
  const grpc::Status deleted = c.delete_job(id, &last);
  ASSERT_TRUE(deleted.ok()) << deleted.error_message();

  // the list loses the job; from then on its feed asks evod again, which no longer has it
  bool gone = false;
  std::int64_t seen = -1;
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (!gone && std::chrono::steady_clock::now() < deadline) {
    std::vector<Event> events;
    feeds.jobs().wait_after(seen, 200ms, &events);
    for (const Event& e : events) {
      seen = e.id;
      if (e.name == "jobs") gone = json::parse(e.data).value("jobs", json::array()).empty();
    }
  }
  ASSERT_TRUE(gone) << "the job list still has " << id;
  const auto again = feeds.job(id);
  EXPECT_NE(again.get(), ended.get());
  const std::vector<Event> after = read_to_end(again->log());
  ASSERT_EQ(after.size(), 1u);
  EXPECT_EQ(after[0].name, "failure");
  EXPECT_EQ(json::parse(after[0].data)["code"], "NOT_FOUND");
  EXPECT_EQ(feeds.watches_started(), 2);
}

// A dashboard server on a free port, serving on its own thread.
class Dashboard {
 public:
  explicit Dashboard(const std::string& evod) : server_([evod] { return client::connect(evod); }, options()) {
    EXPECT_TRUE(server_.bind().is_ok());
    thread_ = std::thread([this] { server_.serve(); });
    http_ = std::make_unique<httplib::Client>("127.0.0.1", server_.port());
    http_->set_read_timeout(60, 0);
  }
  ~Dashboard() {
    server_.stop();
    thread_.join();
  }
  httplib::Client& http() { return *http_; }
  Server& server() { return server_; }

 private:
  static ServerOptions options() {
    ServerOptions o;
    o.port = 0;
    return o;
  }
  Server server_;
  std::thread thread_;
  std::unique_ptr<httplib::Client> http_;
};

// The events an event stream sends until `enough` says stop (then the client goes away) or it ends.
std::vector<Event> stream(httplib::Client& http, const std::string& path, const httplib::Headers& headers,
                          const std::function<bool(const std::vector<Event>&)>& enough) {
  std::vector<Event> events;
  std::string buffer;
  http.Get(path.c_str(), headers, [&](const char* data, std::size_t n) {
    buffer.append(data, n);
    for (std::size_t end; (end = buffer.find("\n\n")) != std::string::npos; buffer.erase(0, end + 2)) {
      Event e;
      std::size_t at = 0;
      const std::string block = buffer.substr(0, end);
      while (at < block.size()) {
        const std::size_t nl = std::min(block.find('\n', at), block.size());
        const std::string line = block.substr(at, nl - at);
        if (line.rfind("id: ", 0) == 0) e.id = std::stoll(line.substr(4));
        if (line.rfind("event: ", 0) == 0) e.name = line.substr(7);
        if (line.rfind("data: ", 0) == 0) e.data = line.substr(6);
        at = nl + 1;
      }
      if (!e.name.empty()) events.push_back(e);
      if (enough(events)) return false;
    }
    return true;
  });
  return events;
}

TEST_F(DashboardFeeds, ABrowserThatGoesAwayLeavesTheStreamForTheNextAndOneWatchServesBoth) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  const std::string id = submit(evod.address(), sphere_job(300));
  Dashboard dash(evod.address());
  const std::string path = "/api/jobs/" + id + "/events";
  // the first browser leaves after a few events
  const auto early = stream(dash.http(), path, {}, [](const std::vector<Event>& e) { return e.size() >= 5; });
  ASSERT_EQ(early.size(), 5u);
  // the next reads it all, and one that reconnects after event 9 gets what follows it
  const auto all = stream(dash.http(), path, {}, [](const std::vector<Event>&) { return false; });
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.back().name, "end");
  EXPECT_EQ(generations(all), reports_of(300));
  const auto resumed = stream(dash.http(), path, {{"Last-Event-ID", "9"}}, [](const std::vector<Event>&) { return false; });
  ASSERT_FALSE(resumed.empty());
  EXPECT_EQ(resumed.front().id, 10);
  EXPECT_EQ(resumed.size(), all.size() - 10);
  EXPECT_EQ(dash.server().feeds().watches_started(), 1);
}

TEST_F(DashboardFeeds, TheApiAnswersErrorsWithTheirCodeAndWhatIsWrong) {
  EvodProcess evod(state(), {});
  ASSERT_TRUE(evod.start());
  Dashboard dash(evod.address());
  auto& http = dash.http();

  auto r = http.Get("/api/jobs/job-999999");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(json::parse(r->body)["code"], "NOT_FOUND");

  r = http.Post("/api/jobs", "not json", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(json::parse(r->body)["message"].get<std::string>().find("{\"preset\": NAME}"), std::string::npos);

  r = http.Post("/api/jobs", R"({"preset": "no-such-preset"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("quadruped-walk"), std::string::npos) << r->body;  // the known names

  r = http.Post("/api/jobs", R"({"job": {"task": "sphere", "dimensions": 0}})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("dimensions"), std::string::npos) << r->body;

  // a job submitted through the API, paused and cancelled through it
  r = http.Post("/api/jobs", json{{"job", json::parse(client::to_json(walk_job(100000)))}}.dump(),
                "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const std::string id = json::parse(r->body)["id"];
  r = http.Post(("/api/jobs/" + id + "/cancel").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  r = http.Post(("/api/jobs/" + id + "/resume").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409) << r->body;
  EXPECT_EQ(json::parse(r->body)["code"], "FAILED_PRECONDITION");

  r = http.Get("/api/presets");
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body).size(), client::preset_names().size());
}

TEST(DashboardPage, TheReplayPageCarriesTheSceneWhereThePageReadsIt) {
  if (!page_built()) GTEST_SKIP() << kPageMissing;
  const std::string page = replay_page(R"({"x":"</script><b>"})");
  const std::string tag = R"(<script type="application/json" id="evo-replay">)";
  const std::size_t at = page.find(tag);
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(page.substr(at + tag.size(), 30), R"({"x":"<\/script><b>"}</script>)");
  EXPECT_EQ(page.size(), page_html().size() + 21);
}

TEST(DashboardListen, BadAddressesAreRefusedNamingTheFlagAndTheValue) {
  EXPECT_EQ(parse_listen("127.0.0.1:8080")->port, 8080);
  EXPECT_EQ(parse_listen("localhost:0")->host, "localhost");
  for (const std::string bad : {"8080", ":80", "host:", "host:http", "host:70000", "host:-1"}) {
    const auto r = parse_listen(bad);
    ASSERT_FALSE(r) << bad;
    EXPECT_NE(r.status().message().find("--listen = \"" + bad + "\""), std::string::npos) << r.status().message();
  }
}

}  // namespace
}  // namespace evo::dashboard
