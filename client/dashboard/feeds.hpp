// The dashboard's bridge from evod's gRPC API to the browsers' server-sent events: one WatchJob stream per
// watched job and one ListJobs poll, whatever the number of browsers, each turned into a log of events that
// any number of readers follow at their own pace.
//
//   JobFeeds feeds(connect, options);
//   auto feed = feeds.job("job-000042");        // starts its WatchJob on first use
//   std::vector<Event> events;
//   feed->wait_after(-1, 15s, &events);         // every event so far, or the next one
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "evo_client.hpp"

namespace evo::dashboard {

// One server-sent event: its id (the index in its log, which a reconnecting browser sends back as
// Last-Event-ID), its name and its data (one line of JSON).
struct Event {
  std::int64_t id = 0;
  std::string name;
  std::string data;
};

// The text of one event on an event stream ("id: ...\nevent: ...\ndata: ...\n\n").
std::string sse_text(const Event& event);

// An append-only log of events with readers that wait for what comes after the last one they saw, keeping
// the latest `keep` events (a reader that fell further behind gets those). It ends once closed: readers get
// what is left, then learn that nothing more comes.
class EventLog {
 public:
  static constexpr std::size_t kKeepAll = SIZE_MAX;
  explicit EventLog(std::size_t keep = kKeepAll) : keep_(keep) {}

  // Adds an event (ignored once closed) and wakes the readers.
  void append(std::string name, std::string data);
  // Adds a last event and ends the log.
  void close(std::string name, std::string data);

  // What wait_after found.
  enum class Wait { kEvents, kTimeout, kEnded };

  // The events after id `last_seen` (-1: all) into `out`, waiting up to `timeout` for one: kEvents when some
  // were copied, kTimeout when none came, kEnded when the log is closed and `last_seen` was its last event.
  Wait wait_after(std::int64_t last_seen, std::chrono::milliseconds timeout, std::vector<Event>* out) const;

  bool closed() const;
  // Events appended so far, those no longer kept included.
  std::int64_t size() const;

 private:
  void add(std::string name, std::string data, bool last);

  const std::size_t keep_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::deque<Event> events_;
  std::int64_t next_id_ = 0;
  bool closed_ = false;
};

// How the feeds talk to evod.
struct FeedOptions {
  // A watch that loses evod reconnects this way before its feed ends with a "lost" event.
  client::RetryPolicy retry;
  // How often the job list is asked for while someone follows it.
  std::chrono::milliseconds list_interval{1000};
  // The job list is no longer asked for when nobody has followed it for this long.
  std::chrono::milliseconds list_idle{10000};
};

// A job's feed: the events of its WatchJob stream, as JSON in protobuf's mapping with the proto's field
// names: "job" (the record: first, then at every state change) and "report" (a finished generation), in
// stream order without repeats; it ends with "end" after the job's final state, or "failure" (data: {"code",
// "message"}: NOT_FOUND for no such job, UNAVAILABLE when evod could not be reached again). A later call of
// JobFeeds::job() after "failure" starts a new feed that watches from the start.
class JobFeed {
 public:
  const EventLog& log() const { return log_; }

 private:
  friend class JobFeeds;
  EventLog log_;
  client::WatchStop stop_;
  std::atomic<bool> failed_{false};
  std::thread thread_;
};

// The feeds of one dashboard: a JobFeed per job, started on first use and kept for later readers, and the
// job list, polled only while followed.
class JobFeeds {
 public:
  // `connect` opens a client of evod; each feed's thread opens its own.
  JobFeeds(std::function<client::Client()> connect, FeedOptions options);
  // Stops every watch and the poll, and waits for their threads.
  ~JobFeeds();
  JobFeeds(const JobFeeds&) = delete;
  JobFeeds& operator=(const JobFeeds&) = delete;

  // The feed of job `id`: the running one, the one that ended with the job, or a new one. An ended feed is
  // kept while the job list has its job; once the job has left the list (deleted, or archived), the next
  // call starts a new feed, which for a deleted job ends with NOT_FOUND.
  std::shared_ptr<const JobFeed> job(const std::string& id);

  // The job list's events: "jobs" (data: ListJobsResponse of every job, all pages) each time it changes, and
  // "failure" (data: {"code", "message"}) when evod does not answer, each time that changes. Following it is
  // what keeps the poll going.
  const EventLog& jobs();

  // WatchJob streams opened so far, for tests and the load check: one per feed started.
  std::int64_t watches_started() const;

 private:
  void watch(const std::string& id, JobFeed* feed);
  void poll_jobs();
  void forget_unlisted(const v1::ListJobsResponse& listed);             // mutex_ held
  bool jobs_followed(std::chrono::steady_clock::time_point now) const;  // mutex_ held

  std::function<client::Client()> connect_;
  FeedOptions options_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<JobFeed>> feeds_;
  std::int64_t watches_started_ = 0;

  EventLog jobs_{1};  // only the latest list matters
  std::condition_variable poll_cv_;
  std::chrono::steady_clock::time_point jobs_followed_at_{};
  bool stopping_ = false;
  std::thread poller_;
};

}  // namespace evo::dashboard
