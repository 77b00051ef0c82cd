// The CUDA device a server admits jobs to, as the job manager sees it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace evo::gpu {

// Name and memory of a device, bytes.
struct DeviceInfo {
  std::string name;
  std::uint64_t total_bytes = 0;
  std::uint64_t free_bytes = 0;  // free now
};

// The current CUDA device, or nothing when the build has no CUDA backend or no device is usable.
std::optional<DeviceInfo> cuda_device_info();

}  // namespace evo::gpu
