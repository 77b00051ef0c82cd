// Marks functions that g++ and nvcc must both compile to the same arithmetic.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__CUDACC__)
#define EVO_HD __host__ __device__ __forceinline__
// for rarely taken paths: kept out of line so that they cost hot loops no registers
#define EVO_HD_COLD inline __host__ __device__ __noinline__
#else
#define EVO_HD inline
#define EVO_HD_COLD inline
#endif

// unrolls the loop that follows in device code (g++ ignores it)
#if defined(__CUDA_ARCH__)
#define EVO_UNROLL _Pragma("unroll")
#else
#define EVO_UNROLL
#endif

namespace evo {

// the bits of a float, without undefined behaviour, on host and device.
EVO_HD std::uint32_t bits_of(float x) {
  std::uint32_t u;
  memcpy(&u, &x, sizeof u);
  return u;
}

// the double whose bits are u.
EVO_HD double double_from_bits(std::uint64_t u) {
  double x;
  memcpy(&x, &u, sizeof x);
  return x;
}

// a quiet NaN float, usable on host and device.
EVO_HD float float_nan() {
  const std::uint32_t u = 0x7FC00000u;
  float x;
  memcpy(&x, &u, sizeof x);
  return x;
}

// true for every float that is neither NaN nor infinite.
EVO_HD bool is_finite(float x) { return (bits_of(x) & 0x7F800000u) != 0x7F800000u; }

// the high 64 bits of the 128-bit product a * b.
EVO_HD std::uint64_t mul_hi64(std::uint64_t a, std::uint64_t b) {
#if defined(__CUDA_ARCH__)
  return __umul64hi(a, b);
#else
  return static_cast<std::uint64_t>((static_cast<unsigned __int128>(a) * b) >> 64);
#endif
}

}  // namespace evo
