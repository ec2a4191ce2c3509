// The task pool: a shared next index, the first error kept, the threads joined.
#include "obsloc/app/parallel_tasks.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace obsloc {

void run_tasks_in_parallel(int jobs, std::size_t count,
                           const std::function<void(std::size_t)>& task) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const int n_workers = std::max(
      1, std::min<int>(jobs > 0 ? jobs : static_cast<int>(hw), static_cast<int>(count)));
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::exception_ptr error;
  auto worker = [&] {
    while (!stop) {
      const std::size_t i = next++;
      if (i >= count) return;
      try {
        task(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        stop = true;
      }
    }
  };
  std::vector<std::thread> threads;
  for (int w = 1; w < n_workers; ++w) threads.emplace_back(worker);
  worker();
  for (auto& t : threads) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace obsloc
