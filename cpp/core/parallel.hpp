// A minimal parallel loop over [0, n) on std::threads: static chunks, deterministic results
// as long as each index writes only its own output.
#pragma once
#include <algorithm>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace pdcal {

// threads <= 0 means all hardware threads.
inline int resolve_threads(int threads) {
  if (threads > 0) return threads;
  unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

// Calls f(begin, end, thread_index) on contiguous chunks. The first exception thrown
// by any chunk (lowest chunk index) is rethrown in the caller after all threads joined.
template <class F>
void parallel_chunks(std::size_t n, int threads, F&& f) {
  int t = std::max(1, std::min<int>(resolve_threads(threads), static_cast<int>(std::max<std::size_t>(n, 1))));
  if (t == 1 || n < 2) {
    f(std::size_t(0), n, 0);
    return;
  }
  std::vector<std::thread> pool;
  std::vector<std::exception_ptr> errors(t);
  std::size_t chunk = (n + t - 1) / t;
  for (int k = 0; k < t; ++k) {
    std::size_t b = k * chunk, e = std::min(n, b + chunk);
    if (b >= e) break;
    pool.emplace_back([&, b, e, k] {
      try {
        f(b, e, k);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (auto& ep : errors)
    if (ep) std::rethrow_exception(ep);
}

template <class F>
void parallel_for(std::size_t n, int threads, F&& f) {
  parallel_chunks(n, threads, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t i = b; i < e; ++i) f(i);
  });
}

}  // namespace pdcal
