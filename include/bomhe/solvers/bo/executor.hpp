#pragma once
// Where independent evaluations run (docs/design.md, "Where evaluations run"). The Bayesian
// optimiser evaluates each batch of proposals through an Executor, and the learners run the
// refinement's per-start local searches through the same one.
//
// The contract is the one a distributed implementation needs: every participant calls map() with the
// same n (the program is deterministic, so every process computes the same batch); each task returns
// its result as a vector of doubles, so results can be serialised and gathered; map() returns them in
// task order, identical on every participant. The caller never sees which thread or process ran a
// task, so its result cannot depend on it.

#include <functional>
#include <memory>
#include <utility>
#include <vector>

namespace bomhe {

class Executor {
 public:
  // Task i's result (any length, the same on every participant).
  using Task = std::function<std::vector<double>(int index)>;
  virtual ~Executor() = default;
  // How many tasks run at once (threads, or processes): the granularity callers batch work by.
  virtual int width() const = 0;
  // Runs task(0), …, task(n − 1), each exactly once, and returns their results in task order. Tasks
  // must be independent (no task reads what another writes). When tasks throw, the exception of the
  // lowest-numbered one is rethrown after every task has ended.
  virtual std::vector<std::vector<double>> map(int n, const Task& task) = 0;

  // The same tasks, each result handed to ready(i, result) on the calling thread in task order, as
  // soon as it and every task before it are done (so a caller can report progress while later tasks
  // run). When a task or ready() throws, no further task starts, the running ones end, and the
  // exception propagates (from the lowest-numbered failed task). The default delivers the results of
  // map() when it returns.
  using Ready = std::function<void(int index, std::vector<double>&& result)>;
  virtual void map_ordered(int n, const Task& task, const Ready& ready) {
    std::vector<std::vector<double>> results = map(n, task);
    for (int i = 0; i < n; ++i) ready(i, std::move(results[static_cast<std::size_t>(i)]));
  }
};

// Tasks on up to `threads` threads of this process (1: in the calling thread, in order).
class ThreadExecutor final : public Executor {
 public:
  explicit ThreadExecutor(int threads);  // throws InvalidInput unless threads >= 1
  int width() const override { return threads_; }
  std::vector<std::vector<double>> map(int n, const Task& task) override;
  void map_ordered(int n, const Task& task, const Ready& ready) override;

 private:
  int threads_;
};

// `executor` when it is set, else a ThreadExecutor of `threads` threads.
std::shared_ptr<Executor> executor_or_threads(std::shared_ptr<Executor> executor, int threads);

}  // namespace bomhe
