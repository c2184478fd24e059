#pragma once
// An Executor that runs tasks the way K processes of an SPMD program would (docs/design.md, "Where
// evaluations run"): "rank" r takes the tasks i ≡ r (mod K), the ranks one after the other in reverse
// order, and every result passes through one flat buffer of lengths and values, as an all-gather
// moves it. A caller whose result depends on which task ran when, or on anything but the returned
// vectors, gives other bits with it than with a ThreadExecutor.

#include <cstddef>
#include <vector>

#include "bomhe/solvers/bo/executor.hpp"

namespace bomhe::test_support {

class StridedExecutor final : public Executor {
 public:
  explicit StridedExecutor(int ranks) : ranks_(ranks) {}
  int width() const override { return ranks_; }
  std::vector<std::vector<double>> map(int n, const Task& task) override {
    std::vector<std::vector<double>> local(static_cast<std::size_t>(n));
    for (int r = ranks_ - 1; r >= 0; --r)
      for (int i = r; i < n; i += ranks_) local[static_cast<std::size_t>(i)] = task(i);
    std::vector<double> wire;  // the gathered buffer: per task its length, then its values
    for (const auto& v : local) {
      wire.push_back(static_cast<double>(v.size()));
      wire.insert(wire.end(), v.begin(), v.end());
    }
    std::vector<std::vector<double>> out(static_cast<std::size_t>(n));
    std::size_t at = 0;
    for (auto& v : out) {
      const std::size_t len = static_cast<std::size_t>(wire[at++]);
      v.assign(wire.begin() + static_cast<std::ptrdiff_t>(at),
               wire.begin() + static_cast<std::ptrdiff_t>(at + len));
      at += len;
    }
    ++calls_;
    tasks_ += n;
    return out;
  }
  int calls() const { return calls_; }  // map() calls
  int tasks() const { return tasks_; }  // tasks run

 private:
  int ranks_;
  int calls_ = 0, tasks_ = 0;
};

}  // namespace bomhe::test_support
