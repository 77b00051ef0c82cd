// A build without CUDA has no device to admit jobs to.
#include "gpu/device_info.hpp"

namespace evo::gpu {

std::optional<DeviceInfo> cuda_device_info() { return std::nullopt; }

}  // namespace evo::gpu
