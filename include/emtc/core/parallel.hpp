// emtc: running independent tasks on all cores (for fits and statistics of very large tables).
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace emtc {

/// Calls task(i) for i in [0, n) on up to hardware_concurrency threads. Callers split work into
/// fixed chunks, so results do not depend on the number of cores. If tasks throw, the exception
/// of the lowest i is rethrown after all tasks have ended.
template <typename Task>
void parallelFor(std::size_t n, Task&& task) {
  const std::size_t threads = std::min<std::size_t>(n, std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::exception_ptr> errors(n);
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < n;) {
      try {
        task(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

/// Table rows per task: large enough that threads pay off, fixed so results are reproducible.
inline constexpr std::size_t kRowsPerTask = 1 << 16;

inline std::size_t taskCount(std::size_t rows) { return (rows + kRowsPerTask - 1) / kRowsPerTask; }

}  // namespace emtc
