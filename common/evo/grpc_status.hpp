// The gRPC status of an evo::Status: one table, for evod's service and the dashboard's API.
#pragma once

#include <grpcpp/support/status.h>

#include "evo/status.hpp"

namespace evo {

grpc::Status to_grpc(const Status& s);

}  // namespace evo
