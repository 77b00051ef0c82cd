#include "dashboard/feeds.hpp"

#include <nlohmann/json.hpp>

#include <set>

namespace evo::dashboard {

std::string sse_text(const Event& event) {
  return "id: " + std::to_string(event.id) + "\nevent: " + event.name + "\ndata: " + event.data + "\n\n";
}

void EventLog::append(std::string name, std::string data) { add(std::move(name), std::move(data), false); }

void EventLog::close(std::string name, std::string data) { add(std::move(name), std::move(data), true); }

void EventLog::add(std::string name, std::string data, bool last) {
  std::lock_guard lock(mutex_);
  if (closed_) return;
  events_.push_back({next_id_++, std::move(name), std::move(data)});
  if (events_.size() > keep_) events_.pop_front();
  closed_ = last;
  changed_.notify_all();
}

EventLog::Wait EventLog::wait_after(std::int64_t last_seen, std::chrono::milliseconds timeout,
                                    std::vector<Event>* out) const {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return next_id_ - 1 > last_seen || closed_; });
  if (next_id_ - 1 <= last_seen) return closed_ ? Wait::kEnded : Wait::kTimeout;
  for (const Event& e : events_)
    if (e.id > last_seen) out->push_back(e);
  return Wait::kEvents;
}

bool EventLog::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

std::int64_t EventLog::size() const {
  std::lock_guard lock(mutex_);
  return next_id_;
}

namespace {

std::string error_json(const grpc::Status& status) {
  return nlohmann::json{{"code", client::status_code_name(status.error_code())}, {"message", status.error_message()}}
      .dump();
}

}  // namespace

JobFeeds::JobFeeds(std::function<client::Client()> connect, FeedOptions options)
    : connect_(std::move(connect)), options_(options), poller_([this] { poll_jobs(); }) {}

JobFeeds::~JobFeeds() {
  std::map<std::string, std::shared_ptr<JobFeed>> feeds;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    feeds.swap(feeds_);
  }
  poll_cv_.notify_all();
  poller_.join();
  for (auto& [id, feed] : feeds) feed->stop_.stop();
  for (auto& [id, feed] : feeds) feed->thread_.join();
}

std::shared_ptr<const JobFeed> JobFeeds::job(const std::string& id) {
  std::lock_guard lock(mutex_);
  auto& slot = feeds_[id];
  // a feed that ended with a failure is replaced (its thread has finished or is about to)
  if (slot && slot->failed_) {
    slot->thread_.join();
    slot.reset();
  }
  if (!slot) {
    slot = std::make_shared<JobFeed>();
    ++watches_started_;
    JobFeed* feed = slot.get();
    feed->thread_ = std::thread([this, id, feed] { watch(id, feed); });
  }
  return slot;
}

void JobFeeds::watch(const std::string& id, JobFeed* feed) {
  client::Client client = connect_();
  client::WatchCallbacks callbacks;
  callbacks.on_event = [&](const v1::WatchJobEvent& event) {
    if (event.has_report())
      feed->log_.append("report", client::to_json(event.report()));
    else if (event.has_job())
      feed->log_.append("job", client::to_json(event.job()));
  };
  const grpc::Status status = client.watch_job(id, 0, callbacks, options_.retry, &feed->stop_);
  if (status.ok()) {
    feed->log_.close("end", "{}");
  } else {
    feed->failed_ = true;
    feed->log_.close("failure", error_json(status));
  }
}

bool JobFeeds::jobs_followed(std::chrono::steady_clock::time_point now) const {
  return now < jobs_followed_at_ + options_.list_idle;
}

const EventLog& JobFeeds::jobs() {
  bool was_idle = false;
  {
    std::lock_guard lock(mutex_);
    const auto now = std::chrono::steady_clock::now();
    was_idle = !jobs_followed(now);
    jobs_followed_at_ = now;
  }
  if (was_idle) poll_cv_.notify_all();  // the poll waits for a follower
  return jobs_;
}

std::int64_t JobFeeds::watches_started() const {
  std::lock_guard lock(mutex_);
  return watches_started_;
}

void JobFeeds::forget_unlisted(const v1::ListJobsResponse& listed) {
  std::set<std::string> ids;
  for (const v1::Job& job : listed.jobs()) ids.insert(job.id());
  // only ended feeds: a running one follows its job, and a job submitted since the list was read is not in it
  for (auto it = feeds_.begin(); it != feeds_.end();) {
    if (it->second->log_.closed() && !ids.contains(it->first)) {
      it->second->thread_.join();  // the log's close is the thread's last step
      it = feeds_.erase(it);
    } else {
      ++it;
    }
  }
}

void JobFeeds::poll_jobs() {
  client::Client client = connect_();
  std::string last;
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    if (!jobs_followed(std::chrono::steady_clock::now())) {
      // nobody follows the list: wait for someone
      poll_cv_.wait(lock, [&] { return stopping_ || jobs_followed(std::chrono::steady_clock::now()); });
      continue;
    }
    lock.unlock();
    v1::ListJobsResponse response;
    const grpc::Status status = client.list_jobs(v1::ListJobsRequest(), true, &response);
    const std::string name = status.ok() ? "jobs" : "failure";
    std::string data = status.ok() ? client::to_json(response) : error_json(status);
    lock.lock();
    // the feeds of jobs that left the list go before a reader can see the list without them
    if (status.ok()) forget_unlisted(response);
    if (name + data != last) {
      last = name + data;
      jobs_.append(name, std::move(data));
    }
    poll_cv_.wait_for(lock, options_.list_interval, [&] { return stopping_; });
  }
}

}  // namespace evo::dashboard
