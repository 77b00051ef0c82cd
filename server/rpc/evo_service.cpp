#include "rpc/evo_service.hpp"

#include <memory>
#include <mutex>

namespace evo::rpc {
namespace {

constexpr std::size_t kChunkBytes = 256 * 1024;

// Finishes a unary call with the manager's answer.
template <class T>
grpc::ServerUnaryReactor* reply(grpc::CallbackServerContext* context, Expected<T> result, T* response) {
  grpc::ServerUnaryReactor* reactor = context->DefaultReactor();
  if (result) *response = std::move(*result);
  reactor->Finish(result ? grpc::Status::OK : to_grpc(result.status()));
  return reactor;
}

// A stream that sends a fixed list of messages, one write in flight.
template <class Message>
class ListReactor final : public grpc::ServerWriteReactor<Message> {
 public:
  ListReactor(std::vector<Message> messages, grpc::Status end) : messages_(std::move(messages)), end_(end) { next(); }
  void OnWriteDone(bool ok) override {
    if (!ok) return this->Finish(grpc::Status(grpc::StatusCode::CANCELLED, "the client went away"));
    next();
  }
  void OnDone() override { delete this; }

 private:
  void next() {
    if (sent_ == messages_.size()) return this->Finish(end_);
    this->StartWrite(&messages_[sent_++]);
  }
  std::vector<Message> messages_;
  grpc::Status end_;
  std::size_t sent_ = 0;
};

// WatchJob: pulls events from a JobWatch; when none is ready, the watch wakes it from the job's
// thread. `Link` outlives the reactor so that a late wake finds it gone instead of freed.
class WatchReactor final : public grpc::ServerWriteReactor<v1::WatchJobEvent> {
 public:
  explicit WatchReactor(std::unique_ptr<jobs::JobWatch> watch)
      : watch_(std::move(watch)), link_(std::make_shared<Link>()) {
    link_->reactor = this;
    std::lock_guard lock(link_->mu);
    pump();
  }

  void OnWriteDone(bool ok) override {
    std::lock_guard lock(link_->mu);
    writing_ = false;
    if (!ok) return end(grpc::Status(grpc::StatusCode::CANCELLED, "the client went away"));
    pump();
  }

  void OnCancel() override {
    std::lock_guard lock(link_->mu);
    cancelled_ = true;
    if (!writing_) end(grpc::Status(grpc::StatusCode::CANCELLED, "watch cancelled"));
  }

  void OnDone() override {
    {
      std::lock_guard lock(link_->mu);
      link_->reactor = nullptr;
    }
    delete this;
  }

 private:
  struct Link {
    std::mutex mu;
    WatchReactor* reactor = nullptr;
  };

  // link_->mu held
  void pump() {
    if (writing_ || ended_) return;
    if (cancelled_) return end(grpc::Status(grpc::StatusCode::CANCELLED, "watch cancelled"));
    const std::weak_ptr<Link> weak = link_;
    auto event = watch_->next([weak] {
      const std::shared_ptr<Link> link = weak.lock();
      if (!link) return;
      std::lock_guard lock(link->mu);
      if (link->reactor) link->reactor->pump();
    });
    if (event) {
      event_ = std::move(*event);
      writing_ = true;
      StartWrite(&event_);
    } else if (watch_->finished()) {
      end(to_grpc(watch_->end_status()));
    }
  }

  void end(const grpc::Status& s) {
    if (ended_) return;
    ended_ = true;
    Finish(s);
  }

  std::unique_ptr<jobs::JobWatch> watch_;
  std::shared_ptr<Link> link_;
  v1::WatchJobEvent event_;
  bool writing_ = false;
  bool cancelled_ = false;
  bool ended_ = false;
};

}  // namespace

grpc::ServerUnaryReactor* EvoService::SubmitJob(grpc::CallbackServerContext* context, const v1::JobSpec* request,
                                                v1::Job* response) {
  return reply(context, manager_.submit(*request), response);
}

grpc::ServerUnaryReactor* EvoService::GetJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                             v1::Job* response) {
  return reply(context, manager_.get(request->id()), response);
}

grpc::ServerUnaryReactor* EvoService::ListJobs(grpc::CallbackServerContext* context, const v1::ListJobsRequest* request,
                                               v1::ListJobsResponse* response) {
  return reply(context, manager_.list(*request), response);
}

grpc::ServerUnaryReactor* EvoService::CancelJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                                v1::Job* response) {
  return reply(context, manager_.cancel(request->id()), response);
}

grpc::ServerUnaryReactor* EvoService::PauseJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                               v1::Job* response) {
  return reply(context, manager_.pause(request->id()), response);
}

grpc::ServerUnaryReactor* EvoService::ResumeJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                                v1::Job* response) {
  return reply(context, manager_.resume(request->id()), response);
}

grpc::ServerUnaryReactor* EvoService::ExtendJob(grpc::CallbackServerContext* context,
                                                const v1::ExtendJobRequest* request, v1::Job* response) {
  return reply(context, manager_.extend(*request), response);
}

grpc::ServerUnaryReactor* EvoService::DeleteJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                                v1::Job* response) {
  return reply(context, manager_.remove(request->id()), response);
}

grpc::ServerUnaryReactor* EvoService::ArchiveJob(grpc::CallbackServerContext* context,
                                                 const v1::ArchiveJobRequest* request, v1::Job* response) {
  return reply(context, manager_.archive(request->id(), request->archived()), response);
}

grpc::ServerUnaryReactor* EvoService::UpdateJobLabels(grpc::CallbackServerContext* context,
                                                      const v1::UpdateJobLabelsRequest* request, v1::Job* response) {
  return reply(context, manager_.update_labels(*request), response);
}

grpc::ServerWriteReactor<v1::WatchJobEvent>* EvoService::WatchJob(grpc::CallbackServerContext*,
                                                                  const v1::WatchJobRequest* request) {
  auto watch = manager_.watch(request->id(), request->from_generation());
  if (!watch) return new ListReactor<v1::WatchJobEvent>({}, to_grpc(watch.status()));
  return new WatchReactor(std::move(*watch));
}

grpc::ServerUnaryReactor* EvoService::GetHistory(grpc::CallbackServerContext* context,
                                                 const v1::GetHistoryRequest* request,
                                                 v1::GetHistoryResponse* response) {
  return reply(context, manager_.history(*request), response);
}

grpc::ServerWriteReactor<v1::ChampionChunk>* EvoService::DownloadChampion(grpc::CallbackServerContext*,
                                                                          const v1::DownloadChampionRequest* request) {
  auto file =
      manager_.champion(request->id(), request->has_generation() ? std::optional(request->generation()) : std::nullopt);
  if (!file) return new ListReactor<v1::ChampionChunk>({}, to_grpc(file.status()));
  std::vector<v1::ChampionChunk> chunks(1);
  *chunks[0].mutable_header() = file->header;
  for (std::size_t at = 0; at < file->bytes.size(); at += kChunkBytes) {
    chunks.emplace_back().set_data(file->bytes.substr(at, kChunkBytes));
  }
  return new ListReactor<v1::ChampionChunk>(std::move(chunks), grpc::Status::OK);
}

grpc::ServerUnaryReactor* EvoService::GetServerInfo(grpc::CallbackServerContext* context,
                                                    const v1::GetServerInfoRequest*, v1::ServerInfo* response) {
  return reply(context, Expected<v1::ServerInfo>(manager_.info()), response);
}

}  // namespace evo::rpc
