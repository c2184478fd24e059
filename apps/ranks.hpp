#pragma once
// The processes of this run: one, or the ranks of `mpirun -n K bomhe ...` when the command was built
// with MPI (apps/mpi/mpi_world.hpp, docs/scale-out.md). Subcommands ask ranks() where they run; with
// one process every call is the plain local one, so a command is written once for both.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/solvers/bo/executor.hpp"

namespace bomhe::cli {

class Ranks {
 public:
  int rank() const;  // 0 with one process: the rank that writes files and shows progress
  int size() const;  // 1 with one process
  // The evaluations of an SPMD learn on the ranks (empty with one process: the options' threads).
  std::shared_ptr<Executor> executor() const;
  // Tasks of `order` on the ranks, each to the next free rank (rank 0 included); done(i, result) on
  // rank 0 for every task, one at a time. One process: work then done, in order.
  void share(const std::vector<int>& order, const std::function<std::string(int)>& work,
             const std::function<void(int, std::string&&)>& done) const;
  void barrier() const;
  // A failure while other ranks may wait: ends the whole job (one process: exits).
  [[noreturn]] void abort(int status) const;
};

// Starts MPI when an MPI launcher started this process (and the command has MPI), for as long as the
// object lives; main() holds one.
class RanksScope {
 public:
  RanksScope(int& argc, char**& argv);
  ~RanksScope();
  RanksScope(const RanksScope&) = delete;
  RanksScope& operator=(const RanksScope&) = delete;
};

Ranks& ranks();

}  // namespace bomhe::cli
