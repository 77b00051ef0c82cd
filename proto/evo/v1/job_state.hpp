// Words for evo.v1.JobState shared by the server and its clients.
#pragma once

#include <string>

#include "evo/v1/evo.pb.h"

namespace evo::v1 {

// The lower-case short name of a state: "queued", "running", ...; "state N" for a value this build does not know.
std::string state_name(JobState state);

// Whether a job in `state` has ended for good (SUCCEEDED, FAILED, CANCELLED).
bool is_final(JobState state);

}  // namespace evo::v1
