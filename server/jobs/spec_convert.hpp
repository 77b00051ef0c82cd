// The wire spec (evo.v1.JobSpec) as the engine's JobSpec: defaults for unset fields, names checked.
//
// Range checks of numbers stay in compile_job() (common/evo/job_spec.hpp), the one place that
// validates a job; this layer checks only what the wire adds: names, labels, enum strings, and
// that robots arrive as built-in names or file text (never a path on the server's disk).
#pragma once

#include "evo/job_spec.hpp"
#include "evo/status.hpp"
#include "evo/v1/evo.pb.h"

namespace evo::jobs {

// Limits of the wire-only fields.
inline constexpr std::size_t kMaxNameBytes = 128;
inline constexpr int kMaxLabels = 32;
inline constexpr std::size_t kMaxLabelKeyBytes = 63;
inline constexpr std::size_t kMaxLabelValueBytes = 256;

// The engine spec of a wire spec; errors name the field, the value and the limit.
Expected<JobSpec> job_spec_from_proto(const v1::JobSpec& wire);

}  // namespace evo::jobs
