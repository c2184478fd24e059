#pragma once
// The ranks of `mpirun -n K bomhe ...` on OpenMPI (docs/scale-out.md). Built only when MPI is found
// (CMake option BOMHE_MPI); nothing here includes <mpi.h>, so its users build without the MPI
// headers. Waits never spin: every wait tests its request and sleeps between tests, so that idle
// ranks leave the cores to the working ones when ranks outnumber cores (--oversubscribe).

#include <functional>
#include <string>
#include <vector>

#include "bomhe/solvers/bo/executor.hpp"

namespace bomhe::mpi {

// True when the environment says an MPI launcher started this process (OpenMPI, PMI, PMIx).
bool launched();

// MPI for the process's lifetime: the constructor initialises it (threads: the dispatcher of
// share_dynamically runs beside the main thread), the destructor finalises it.
class World {
 public:
  World(int& argc, char**& argv);
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  // Every rank waits here until all arrive.
  void barrier() const;
  // Ends every rank of the job with `status` (a rank that fails while others wait on it).
  [[noreturn]] void abort(int status) const;

  // Dynamic sharing (an SPMD call: every rank calls it). Rank 0 hands the tasks of `order` out in that
  // order, each to the next free rank, itself included (its dispatcher runs in a thread of its own);
  // work(i) runs task i on the rank that took it and returns its result as bytes; done(i, result) runs
  // on rank 0 for every task, one at a time, as results arrive. `order` matters on rank 0 only. A
  // throwing work() or done() aborts the job (work should report a failure in its result).
  void share_dynamically(const std::vector<int>& order, const std::function<std::string(int)>& work,
                         const std::function<void(int, std::string&&)>& done) const;

 private:
  int rank_ = 0, size_ = 1;
  bool threads_ = false;  // the library allows a second thread to call MPI
};

// The executor of an SPMD learn (docs/design.md, "Where evaluations run"): every rank calls map()
// with the same n; rank r runs the tasks i ≡ r (mod K) and the results are all-gathered (lengths,
// then values), so every rank returns the same vectors. A task that throws on one rank makes every
// rank throw (std::runtime_error naming the task and the message).
class MpiExecutor final : public Executor {
 public:
  explicit MpiExecutor(const World& world) : world_(world) {}
  int width() const override { return world_.size(); }
  std::vector<std::vector<double>> map(int n, const Task& task) override;

 private:
  const World& world_;
};

}  // namespace bomhe::mpi
