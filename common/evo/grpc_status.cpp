#include "evo/grpc_status.hpp"

#include <utility>

namespace evo {

grpc::Status to_grpc(const Status& s) {
  static constexpr std::pair<StatusCode, grpc::StatusCode> kCodes[] = {
      {StatusCode::kOk, grpc::StatusCode::OK},
      {StatusCode::kInvalidArgument, grpc::StatusCode::INVALID_ARGUMENT},
      {StatusCode::kNotFound, grpc::StatusCode::NOT_FOUND},
      {StatusCode::kFailedPrecondition, grpc::StatusCode::FAILED_PRECONDITION},
      {StatusCode::kResourceExhausted, grpc::StatusCode::RESOURCE_EXHAUSTED},
      {StatusCode::kUnavailable, grpc::StatusCode::UNAVAILABLE},
      {StatusCode::kInternal, grpc::StatusCode::INTERNAL},
  };
  for (const auto& [ours, theirs] : kCodes) {
    if (ours == s.code()) return {theirs, s.message()};
  }
  return {grpc::StatusCode::UNKNOWN, s.message()};
}

}  // namespace evo
