#include "bomhe/solvers/bo/executor.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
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

void ThreadExecutor::map_ordered(int n, const Task& task, const Ready& ready) {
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
    for (std::size_t i = 0; i < count; ++i) {
      one(i);
      if (errors[i]) std::rethrow_exception(errors[i]);
      ready(static_cast<int>(i), std::move(out[i]));
    }
    return;
  }
  std::mutex mutex;
  std::condition_variable finished;
  std::vector<char> done(count, 0);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::vector<std::thread> pool;
  for (std::size_t w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < count && !stop; i = next++) {
        one(i);
        {
          std::lock_guard<std::mutex> lock(mutex);
          done[i] = 1;
        }
        finished.notify_all();
      }
    });
  // Task i is always taken while nothing failed (stop is set only below), so the wait ends.
  std::exception_ptr failure;
  for (std::size_t i = 0; i < count && !failure; ++i) {
    {
      std::unique_lock<std::mutex> lock(mutex);
      finished.wait(lock, [&] { return done[i] != 0; });
    }
    if (errors[i]) {
      failure = errors[i];
      break;
    }
    try {
      ready(static_cast<int>(i), std::move(out[i]));
    } catch (...) {
      failure = std::current_exception();
    }
  }
  stop = true;
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

std::shared_ptr<Executor> executor_or_threads(std::shared_ptr<Executor> executor, int threads) {
  return executor ? std::move(executor) : std::make_shared<ThreadExecutor>(threads);
}

}  // namespace bomhe
