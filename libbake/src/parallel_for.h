// The bake's one parallel loop: body(i) for every i in [0, count), in any order, on as many
// threads as tbb::global_control allows (the command line's --threads).
//
// Normally TBB's work stealing. Built with PROBEFORGE_BAKE_STD_THREADS (the ThreadSanitizer
// build) it runs on plain std::threads handing out indices from one atomic counter instead:
// TBB is not built with TSan, so TSan cannot see the synchronisation inside it and would
// report every hand-off between the caller and a TBB worker as a race. std::thread, the
// atomic and the joins are all seen, so what TSan reports there is a race of ours.
#pragma once

#include <cstddef>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#if PROBEFORGE_BAKE_STD_THREADS
#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>
#endif

namespace probeforge::bake::detail {

template <class Body>
void parallel_for_each_index(std::size_t count, const Body& body) {
#if PROBEFORGE_BAKE_STD_THREADS
  const std::size_t allowed =
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  const std::size_t threads = std::max<std::size_t>(1, std::min(count, allowed));
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1, std::memory_order_relaxed)) < count;) {
      try {
        body(i);
      } catch (...) {
        // Like TBB: the first exception reaches the caller, and no new index starts.
        const std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next.store(count, std::memory_order_relaxed);
      }
    }
  };
  std::vector<std::thread> helpers;
  for (std::size_t t = 1; t < threads; ++t) helpers.emplace_back(work);
  work();
  for (std::thread& h : helpers) h.join();
  if (failure) std::rethrow_exception(failure);
#else
  tbb::parallel_for(std::size_t(0), count, body);
#endif
}

}  // namespace probeforge::bake::detail
