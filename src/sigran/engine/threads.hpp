// The OpenMP team as the engine and the integrator use it: thread ids and the static share of a range
// that each thread of a region takes, so that per-thread sums always run in the same order.
#pragma once

#include <cstdint>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sigran {

inline int max_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}
inline int thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}
inline int threads_here() {  // in the enclosing parallel region (OpenMP may give fewer than asked)
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}
// This thread's share of [0, n) in the enclosing region: the contiguous ranges of schedule(static) as
// libgomp deals them (the first n % T threads one more), so that the per-thread sums are unchanged.
inline std::pair<std::int64_t, std::int64_t> thread_range(std::int64_t n) {
  const std::int64_t t = thread_id(), threads = threads_here();
  std::int64_t q = n / threads, extra = n % threads;
  if (t < extra) ++q, extra = 0;
  const std::int64_t lo = q * t + extra;
  return {lo, lo + q};
}

}  // namespace sigran
