// The evo.v1.Evo service: thin callback-API handlers over the job manager. Each parses its
// request, makes one call into the manager, maps the result through one table to grpc::Status
// and finishes; the two streams are fed by reactors that never block.
#pragma once

#include <grpcpp/grpcpp.h>

#include "evo/grpc_status.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.grpc.pb.h"
#include "jobs/job_manager.hpp"

namespace evo::rpc {

class EvoService final : public v1::Evo::CallbackService {
 public:
  explicit EvoService(jobs::JobManager& manager) : manager_(manager) {}

  grpc::ServerUnaryReactor* SubmitJob(grpc::CallbackServerContext* context, const v1::JobSpec* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                   v1::Job* response) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* context, const v1::ListJobsRequest* request,
                                     v1::ListJobsResponse* response) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* PauseJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                     v1::Job* response) override;
  grpc::ServerUnaryReactor* ResumeJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* ExtendJob(grpc::CallbackServerContext* context, const v1::ExtendJobRequest* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* DeleteJob(grpc::CallbackServerContext* context, const v1::JobRequest* request,
                                      v1::Job* response) override;
  grpc::ServerUnaryReactor* ArchiveJob(grpc::CallbackServerContext* context, const v1::ArchiveJobRequest* request,
                                       v1::Job* response) override;
  grpc::ServerUnaryReactor* UpdateJobLabels(grpc::CallbackServerContext* context,
                                            const v1::UpdateJobLabelsRequest* request, v1::Job* response) override;
  grpc::ServerWriteReactor<v1::WatchJobEvent>* WatchJob(grpc::CallbackServerContext* context,
                                                        const v1::WatchJobRequest* request) override;
  grpc::ServerUnaryReactor* GetHistory(grpc::CallbackServerContext* context, const v1::GetHistoryRequest* request,
                                       v1::GetHistoryResponse* response) override;
  grpc::ServerWriteReactor<v1::ChampionChunk>* DownloadChampion(grpc::CallbackServerContext* context,
                                                                const v1::DownloadChampionRequest* request) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* context, const v1::GetServerInfoRequest* request,
                                          v1::ServerInfo* response) override;

 private:
  jobs::JobManager& manager_;
};

}  // namespace evo::rpc
