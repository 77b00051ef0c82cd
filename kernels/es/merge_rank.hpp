// Ranking a replacement's pool by merging (replace.hpp's "rank" step as the CUDA step runs it):
// the parents are best first already, because every step writes them in rank order, so only
// the offspring are sorted, and each entry's rank is its place among its own kind plus how many
// of the other kind rank before it. On a tie the parents rank first, as they come first in the
// pool: the order of a stable sort of the whole pool by key, which replace_ref runs.
//
// Host/device functions: replace.cu calls them from its kernels, the CPU tests against
// std::stable_sort.
#pragma once

#include <cstdint>

#include "es/replace.hpp"
#include "evo/hd.hpp"

namespace evo::es {

// An offspring's value in the offspring sort: its key with its index below it. Key and index
// together are distinct, so any sort of these values gives a stable sort's order of the keys.
EVO_HD std::uint64_t offspring_sort_value(std::uint32_t key, int offspring) {
  return static_cast<std::uint64_t>(key) << 32 | static_cast<std::uint32_t>(offspring);
}

// How many of n ascending values get(0), get(1), ... are below x (kStrict: at or below x).
template <bool kStrict, class T, class Get>
EVO_HD int count_below(int n, Get get, T x) {
  int lo = 0;
  while (n > 0) {
    const int half = n / 2;
    const T v = get(lo + half);
    if (kStrict ? v <= x : v < x) {
      lo += half + 1;
      n -= half + 1;
    } else {
      n = half;
    }
  }
  return lo;
}

// The most chunks of sorted offspring that merge_ranks searches.
inline constexpr int kMaxSortedChunks = 16;

// How many of the `count` offspring sort values in `sorted`, in chunks of `chunk` each sorted on
// its own (kChunks of them at most, at least two), are below x, leaving out chunk `skip` (none if
// it is -1): the chunks' binary searches run in lockstep, so that their loads overlap.
template <int kChunks>
EVO_HD int count_below_in_lockstep(const std::uint64_t* sorted, int count, int chunk, std::uint64_t x, int skip) {
  static_assert(kChunks >= 2 && kChunks <= kMaxSortedChunks);
  int lo[kChunks];
  int len[kChunks];
  EVO_UNROLL
  for (int k = 0; k < kChunks; ++k) {
    const int left = count - k * chunk;  // this chunk's values and the later chunks'
    lo[k] = k * chunk;
    len[k] = left < 0 || k == skip ? 0 : (left < chunk ? left : chunk);
  }
  int searching = 1;
  while (searching) {
    searching = 0;
    EVO_UNROLL
    for (int k = 0; k < kChunks; ++k) {
      if (len[k] == 0) continue;
      const int half = len[k] / 2;
      if (sorted[lo[k] + half] < x) {
        lo[k] += half + 1;
        len[k] -= half + 1;
      } else {
        len[k] = half;
      }
      searching |= len[k];
    }
  }
  int below = 0;
  EVO_UNROLL
  for (int k = 0; k < kChunks; ++k) below += lo[k] - k * chunk;  // 0 for a chunk past the end or skipped
  return below;
}

// The same for up to kChunks chunks; one chunk (the fused step's) is a plain binary search, as
// the lockstep bookkeeping buys nothing there.
template <int kChunks>
EVO_HD int count_below_chunks(const std::uint64_t* sorted, int count, int chunk, std::uint64_t x, int skip) {
  static_assert(kChunks >= 1 && kChunks <= kMaxSortedChunks);
  if constexpr (kChunks == 1) {
    if (skip == 0) return 0;
    return count_below<false>(
        count < chunk ? count : chunk, [&](int i) { return sorted[i]; }, x);
  } else {
    return count_below_in_lockstep<kChunks>(sorted, count, chunk, x, skip);
  }
}

// Ranks pool entries first, first + step, ... of replacement a: `sorted` holds the offspring's
// sort values in chunks of `chunk` (at most kChunks, each sorted ascending),
// parent_key(i) is parent i's key (ascending in i); rank(r, key, entry) receives each entry's rank.
// An offspring's place among the offspring is its place in its own chunk plus the searches of
// the others; with one chunk it is where the sort put it.
template <int kChunks, class ParentKey, class Rank>
EVO_HD void merge_ranks(const ReplaceArgs& a, const std::uint64_t* sorted, int chunk, ParentKey parent_key, int first,
                        int step, Rank rank) {
  const int n = a.parents_in + a.offspring_in;
  for (int e = first; e < n; e += step) {
    if (e < a.parents_in) {
      const std::uint32_t k = parent_key(e);
      rank(e + count_below_chunks<kChunks>(sorted, a.offspring_in, chunk, offspring_sort_value(k, 0), -1), k, e);
    } else {
      const int s = e - a.parents_in;  // its place in the sorted chunks
      const std::uint64_t x = sorted[s];
      const auto k = static_cast<std::uint32_t>(x >> 32);
      const int j = static_cast<int>(x & 0xFFFFFFFFu);
      const int own = s / chunk;
      const int below = s - own * chunk + count_below_chunks<kChunks>(sorted, a.offspring_in, chunk, x, own);
      rank(below + count_below<true>(a.parents_in, parent_key, k), k, a.parents_in + j);
    }
  }
}

}  // namespace evo::es
