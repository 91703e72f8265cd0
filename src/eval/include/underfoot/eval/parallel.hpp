#pragma once
/// Host-side work sharing: items 0..n-1 handed to `threads` threads (the caller's thread is one),
/// in order of index; the first exception, of an item or of the progress callback, stops the
/// hand-out and is rethrown to the caller once every thread has stopped.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace underfoot::eval {

/// Runs work(i) for every i < n; progress(done, n) after each item, serialised, done counting up.
inline void ParallelFor(std::size_t n, std::size_t threads, const std::function<void(std::size_t)>& work,
                        const std::function<void(std::size_t, std::size_t)>& progress = {}) {
  std::atomic<std::size_t> next{0};
  std::size_t done = 0;  // under `mu`
  std::mutex mu;
  std::exception_ptr error;
  // The first failure is kept under `mu`; setting `next` to n ends the hand-out.
  const auto fail = [&] {
    if (!error) error = std::current_exception();
    next = n;
  };
  const auto worker = [&] {
    for (;;) {
      const std::size_t i = next++;
      if (i >= n) return;
      try {
        work(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mu);
        fail();
        return;
      }
      if (progress) {
        const std::lock_guard<std::mutex> lock(mu);
        if (error) return;  // no report after a failure
        try {
          progress(++done, n);  // counted under the lock: the reports count up 1, 2, ..., n
        } catch (...) {
          fail();
          return;
        }
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < std::max<std::size_t>(threads, 1); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace underfoot::eval
