#pragma once
// Deterministic threading: each thread gets a static index range and writes its partial
// results to its own slot; slots are combined in thread order. Same thread count → same bits.
#include <omp.h>

#include <algorithm>
#include <cstddef>
#include <vector>

namespace resos::kernels {

struct IndexRange {
  std::size_t begin, end;
};

// Splits [0, n) into `parts` contiguous ranges of near-equal length.
inline IndexRange static_range(std::size_t n, int part, int parts) {
  const std::size_t chunk = n / parts, extra = n % parts;
  const std::size_t p = static_cast<std::size_t>(part);
  const std::size_t begin = p * chunk + std::min(p, extra);
  return {begin, begin + chunk + (p < extra ? 1 : 0)};
}

// Runs body(t, range, out) on each thread t over its static range of [0, n), each thread into
// its own vector, and joins the vectors in thread order: a body that appends in index order
// gives one thread's result on any thread count.
template <class T, class Body>
std::vector<T> joined_by_range(std::size_t n, int threads, Body body) {
  std::vector<std::vector<T>> part(static_cast<std::size_t>(threads));
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    body(t, static_range(n, t, threads), part[static_cast<std::size_t>(t)]);
  }
  std::vector<T> out;
  for (const std::vector<T>& p : part) out.insert(out.end(), p.begin(), p.end());
  return out;
}

}  // namespace resos::kernels
