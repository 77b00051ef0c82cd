#include "dashboard/feeds.hpp"

#include <nlohmann/json.hpp>

namespace evo::dashboard {

std::string sse_text(const Event& event) {
  return "id: " + std::to_string(event.id) + "\nevent: " + event.name + "\ndata: " + event.data + "\n\n";
}

void EventLog::append(std::string name, std::string data) {
  std::lock_guard lock(mutex_);
  if (closed_) return;
  events_.push_back({next_id_++, std::move(name), std::move(data)});
  if (events_.size() > keep_) events_.pop_front();
  changed_.notify_all();
}

void EventLog::close(std::string name, std::string data) {
  std::lock_guard lock(mutex_);
  if (closed_) return;
  events_.push_back({next_id_++, std::move(name), std::move(data)});
  if (events_.size() > keep_) events_.pop_front();
  closed_ = true;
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

const EventLog& JobFeeds::jobs() {
  {
    std::lock_guard lock(mutex_);
    jobs_followed_at_ = std::chrono::steady_clock::now();
  }
  poll_cv_.notify_all();
  return jobs_;
}

std::int64_t JobFeeds::watches_started() const {
  std::lock_guard lock(mutex_);
  return watches_started_;
}

void JobFeeds::poll_jobs() {
  client::Client client = connect_();
  std::string last;
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    const auto idle_since = jobs_followed_at_ + options_.list_idle;
    if (std::chrono::steady_clock::now() >= idle_since) {
      // nobody follows the list: wait for someone
      poll_cv_.wait(lock, [&] { return stopping_ || std::chrono::steady_clock::now() < jobs_followed_at_ + options_.list_idle; });
      continue;
    }
    lock.unlock();
    v1::ListJobsResponse response;
    const grpc::Status status = client.list_jobs(v1::ListJobsRequest(), true, &response);
    const std::string name = status.ok() ? "jobs" : "failure";
    std::string data = status.ok() ? client::to_json(response) : error_json(status);
    if (name + data != last) {
      last = name + data;
      jobs_.append(name, std::move(data));
    }
    lock.lock();
    poll_cv_.wait_for(lock, options_.list_interval, [&] { return stopping_; });
  }
}

}  // namespace evo::dashboard
