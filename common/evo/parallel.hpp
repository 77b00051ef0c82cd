// A fork-join loop over [0, n) on a few host threads.
#pragma once

#include <algorithm>
#include <thread>
#include <vector>

namespace evo {

// The number of threads that `threads` asks for: itself, or one per core when 0.
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// Calls body(i) for every i in [0, n), split into contiguous chunks over `threads`
// threads. body must not throw; what it computes for i must not depend on the split.
template <class Body>
void parallel_for(int n, int threads, Body body) {
  const int t = std::min(resolve_threads(threads), n);
  if (t <= 1) {
    for (int i = 0; i < n; ++i) body(i);
    return;
  }
  std::vector<std::jthread> pool;
  pool.reserve(static_cast<std::size_t>(t));
  for (int w = 0; w < t; ++w) {
    const int begin = static_cast<int>(static_cast<long long>(n) * w / t);
    const int end = static_cast<int>(static_cast<long long>(n) * (w + 1) / t);
    pool.emplace_back([=] {
      for (int i = begin; i < end; ++i) body(i);
    });
  }
}

}  // namespace evo
