// The one summation order that every backend uses, so that sums agree bit for bit.
//
// A sum over n terms is defined as: 32 lanes, lane l adds terms l, l + 32, l + 64, ...
// in ascending order starting from 0.0; then lanes combine pairwise, lane l += lane
// l + offset for offset = 16, 8, 4, 2, 1. A CUDA warp computes exactly this with a
// strided loop and __shfl_down_sync; the CPU emulates the 32 lanes.
#pragma once

#include "evo/hd.hpp"

namespace evo {

inline constexpr int kSumLanes = 32;

// The defined sum of term(k) for k in [0, n), computed sequentially on the host.
template <class Term>
double lane_sum_host(int n, Term term) {
  double lane[kSumLanes];
  for (int l = 0; l < kSumLanes; ++l) {
    double acc = 0.0;
    for (int k = l; k < n; k += kSumLanes) acc = acc + term(k);
    lane[l] = acc;
  }
  for (int offset = kSumLanes / 2; offset > 0; offset /= 2) {
    for (int l = 0; l < offset; ++l) lane[l] = lane[l] + lane[l + offset];
  }
  return lane[0];
}

#if defined(__CUDACC__)
// The same sum computed by one full warp; every lane returns the result.
template <class Term>
__device__ double lane_sum_warp(int n, Term term) {
  const int l = static_cast<int>(threadIdx.x) % kSumLanes;
  double acc = 0.0;
  // unrolled so that several terms' loads are in flight; the additions stay in order
#pragma unroll 8
  for (int k = l; k < n; k += kSumLanes) acc = acc + term(k);
  for (int offset = kSumLanes / 2; offset > 0; offset /= 2) {
    acc = acc + __shfl_down_sync(0xFFFFFFFFu, acc, offset);
  }
  return __shfl_sync(0xFFFFFFFFu, acc, 0);
}
#endif

}  // namespace evo
