#include "bomhe/solvers/bo/executor.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <string>
#include <thread>

#include "bomhe/models/types.hpp"

namespace bomhe {

ThreadExecutor::ThreadExecutor(int threads) : threads_(threads) {
  if (threads < 1) throw InvalidInput("ThreadExecutor: threads must be >= 1, got " + std::to_string(threads));
}

std::vector<std::vector<double>> ThreadExecutor::map(int n, const Task& task) {
  const std::size_t count = static_cast<std::size_t>(std::max(n, 0));
  std::vector<std::vector<double>> out(count);
  std::vector<std::exception_ptr> errors(count);
  auto one = [&](std::size_t i) {
    try {
      out[i] = task(static_cast<int>(i));
    } catch (...) {
      errors[i] = std::current_exception();
    }
  };
  const std::size_t workers = std::min(static_cast<std::size_t>(threads_), count);
  if (workers <= 1) {
    for (std::size_t i = 0; i < count; ++i) one(i);
  } else {
    // Each worker takes the next task: the assignment varies from run to run, the results do not.
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> pool;
    for (std::size_t w = 0; w < workers; ++w)
      pool.emplace_back([&] {
        for (std::size_t i = next++; i < count; i = next++) one(i);
      });
    for (auto& t : pool) t.join();
  }
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

std::shared_ptr<Executor> executor_or_threads(std::shared_ptr<Executor> executor, int threads) {
  return executor ? std::move(executor) : std::make_shared<ThreadExecutor>(threads);
}

}  // namespace bomhe
