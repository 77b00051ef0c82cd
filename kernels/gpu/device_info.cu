#include <cuda_runtime.h>

#include "gpu/device_info.hpp"

namespace evo::gpu {

std::optional<DeviceInfo> cuda_device_info() {
  int device = 0;
  cudaDeviceProp prop{};
  std::size_t free = 0, total = 0;
  if (cudaGetDevice(&device) != cudaSuccess || cudaGetDeviceProperties(&prop, device) != cudaSuccess ||
      cudaMemGetInfo(&free, &total) != cudaSuccess) {
    cudaGetLastError();  // clear the sticky-free error so later calls start clean
    return std::nullopt;
  }
  return DeviceInfo{prop.name, total, free};
}

}  // namespace evo::gpu
