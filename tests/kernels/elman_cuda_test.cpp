// The CUDA Elman step against the CPU reference, bit for bit, over several steps, idle and fresh
// robots included.
#include <cuda_runtime.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "control/elman.hpp"
#include "es/engine.hpp"

namespace evo::control {
namespace {

template <class T>
T* device_copy(const std::vector<T>& host) {
  T* d = nullptr;
  EXPECT_EQ(cudaMalloc(&d, host.size() * sizeof(T)), cudaSuccess);
  EXPECT_EQ(cudaMemcpy(d, host.data(), host.size() * sizeof(T), cudaMemcpyHostToDevice), cudaSuccess);
  return d;
}

template <class T>
std::vector<T> host_copy(const T* d, std::size_t n) {
  std::vector<T> host(n);
  EXPECT_EQ(cudaMemcpy(host.data(), d, n * sizeof(T), cudaMemcpyDeviceToHost), cudaSuccess);
  return host;
}

TEST(ElmanCuda, IsBitIdenticalToTheCpuReference) {
  if (!es::cuda_device_available()) GTEST_SKIP() << "no CUDA device on this machine";
  struct Case {
    int hidden, robots, warps;
  };
  for (const Case& c : {Case{1, 1, 1}, Case{7, 13, 2}, Case{64, 1000, 4}, Case{1000, 50, 8}, Case{1024, 20, 32},
                        Case{2048, 8, 16}, Case{32, 10000, 4}}) {
    const ElmanShape shape{41, c.hidden, 15};
    const std::int64_t stride = (shape.genome_length() + 31) / 32 * 32;
    const int genomes = c.robots < 64 ? c.robots : 64;
    std::vector<float> genes(static_cast<std::size_t>(stride * genomes));
    for (std::size_t i = 0; i < genes.size(); ++i) genes[i] = static_cast<float>(std::sin(1.3 * i) * 0.3);
    std::vector<std::int32_t> rows(static_cast<std::size_t>(c.robots));
    for (int r = 0; r < c.robots; ++r) rows[static_cast<std::size_t>(r)] = (r * 7) % genomes;
    std::vector<float> x(static_cast<std::size_t>(c.robots) * shape.inputs);
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(std::cos(0.7 * i));
    std::vector<float> context(static_cast<std::size_t>(c.robots) * shape.hidden, 0.0f);
    std::vector<float> y(static_cast<std::size_t>(c.robots) * shape.outputs, 0.0f);
    float* d_genes = device_copy(genes);
    std::int32_t* d_rows = device_copy(rows);
    float* d_x = device_copy(x);
    float* d_context = device_copy(context);
    float* d_y = device_copy(y);
    // the last step has idle robots (every fifth) and fresh ones (every fourth)
    std::vector<std::int32_t> last_rows = rows;
    std::vector<std::uint8_t> fresh(static_cast<std::size_t>(c.robots), 0);
    for (int r = 0; r < c.robots; ++r) {
      if (r % 5 == 3) last_rows[static_cast<std::size_t>(r)] = kIdleRow;
      if (r % 4 == 1) fresh[static_cast<std::size_t>(r)] = 1;
    }
    std::int32_t* d_last_rows = device_copy(last_rows);
    std::uint8_t* d_fresh = device_copy(fresh);
    for (int step = 0; step < 4; ++step) {
      const bool last = step == 3;
      elman_step_ref({shape, genes.data(), stride, last ? last_rows.data() : rows.data(), c.robots, x.data(),
                      context.data(), y.data(), last ? fresh.data() : nullptr},
                     2);
      ASSERT_TRUE(elman_step_cuda({shape, d_genes, stride, last ? d_last_rows : d_rows, c.robots, d_x, d_context, d_y,
                                   last ? d_fresh : nullptr},
                                  nullptr, c.warps)
                      .is_ok());
      ASSERT_EQ(cudaDeviceSynchronize(), cudaSuccess);
      const auto gpu_context = host_copy(d_context, context.size());
      const auto gpu_y = host_copy(d_y, y.size());
      EXPECT_EQ(std::memcmp(gpu_context.data(), context.data(), context.size() * sizeof(float)), 0)
          << "hidden " << c.hidden << " robots " << c.robots << " step " << step;
      EXPECT_EQ(std::memcmp(gpu_y.data(), y.data(), y.size() * sizeof(float)), 0)
          << "hidden " << c.hidden << " robots " << c.robots << " step " << step;
    }
    cudaFree(d_genes);
    cudaFree(d_rows);
    cudaFree(d_last_rows);
    cudaFree(d_fresh);
    cudaFree(d_x);
    cudaFree(d_context);
    cudaFree(d_y);
  }
}

}  // namespace
}  // namespace evo::control
