#include "mpi/mpi_world.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <mutex>
#include <stdexcept>
#include <thread>

namespace bomhe::mpi {

// Every call goes to the PMPI_ entry points, which every MPI exports: Ipopt's sequential MUMPS brings
// libmpiseq, a stand-in that defines MPI_Init, MPI_Comm_rank, MPI_Finalize, ... as no-ops, and the
// dynamic linker may bind the plain names to it (every rank would then be rank 0 and never finalise).

namespace {

constexpr int kRequestTag = 1, kReplyTag = 2;

// Tests the request until it completes, a few times at once and then with a short sleep between
// tests: a blocking MPI wait polls at full speed and would take the core from a rank that works.
void polite_wait(MPI_Request& request) {
  int flag = 0;
  for (int spins = 0;; ++spins) {
    PMPI_Test(&request, &flag, MPI_STATUS_IGNORE);
    if (flag) return;
    if (spins > 64) std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

int tasks_of(int rank, int ranks, int n) { return rank < n ? (n - rank + ranks - 1) / ranks : 0; }

}  // namespace

bool launched() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    if (std::getenv(name)) return true;
  return false;
}

World::World(int& argc, char**& argv) {
  int provided = MPI_THREAD_SINGLE;
  PMPI_Init_thread(&argc, &argv, MPI_THREAD_SERIALIZED, &provided);
  threads_ = provided >= MPI_THREAD_SERIALIZED;
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
}

World::~World() {
  barrier();  // MPI_Finalize would wait for the slowest rank at full speed
  PMPI_Finalize();
}

void World::barrier() const {
  MPI_Request request;
  PMPI_Ibarrier(MPI_COMM_WORLD, &request);
  polite_wait(request);
}

void World::abort(int status) const {
  std::cerr.flush();
  PMPI_Abort(MPI_COMM_WORLD, status);
  std::_Exit(status);
}

void World::share_dynamically(const std::vector<int>& order, const std::function<std::string(int)>& work,
                              const std::function<void(int, std::string&&)>& done) const {
  auto fail = [this](const char* where, const std::exception* e) {
    std::cerr << "bomhe: rank " << rank_ << ": " << where << ": " << (e ? e->what() : "unknown error")
              << "\n";
    abort(1);
  };
  if (rank_ != 0) {
    // A worker: ask for a task (sending the previous result), run it, repeat until told to stop.
    std::string message(sizeof(std::int32_t), '\0');
    std::int32_t index = -1;
    for (;;) {
      std::memcpy(message.data(), &index, sizeof index);
      MPI_Request request;
      PMPI_Isend(message.data(), static_cast<int>(message.size()), MPI_BYTE, 0, kRequestTag, MPI_COMM_WORLD,
                 &request);
      polite_wait(request);
      PMPI_Irecv(&index, 1, MPI_INT32_T, 0, kReplyTag, MPI_COMM_WORLD, &request);
      polite_wait(request);
      if (index < 0) return;
      std::string result;
      try {
        result = work(index);
      } catch (const std::exception& e) {
        fail("work", &e);
      } catch (...) {
        fail("work", nullptr);
      }
      message.resize(sizeof index);
      message += result;
    }
  }

  std::mutex mutex;  // the queue, and done() one at a time
  std::size_t next = 0;
  auto take = [&]() -> std::int32_t {
    std::lock_guard<std::mutex> lock(mutex);
    return next < order.size() ? order[next++] : -1;
  };
  auto deliver = [&](int index, std::string&& result) {
    std::lock_guard<std::mutex> lock(mutex);
    try {
      done(index, std::move(result));
    } catch (const std::exception& e) {
      fail("done", &e);
    } catch (...) {
      fail("done", nullptr);
    }
  };
  auto dispatch = [&] {
    // Only this thread calls MPI while it runs (MPI_THREAD_SERIALIZED is enough).
    int active = size_ - 1;
    std::string buffer;
    while (active > 0) {
      int flag = 0;
      MPI_Status status;
      PMPI_Iprobe(MPI_ANY_SOURCE, kRequestTag, MPI_COMM_WORLD, &flag, &status);
      if (!flag) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        continue;
      }
      int bytes = 0;
      PMPI_Get_count(&status, MPI_BYTE, &bytes);
      buffer.resize(static_cast<std::size_t>(bytes));
      PMPI_Recv(buffer.data(), bytes, MPI_BYTE, status.MPI_SOURCE, kRequestTag, MPI_COMM_WORLD,
                MPI_STATUS_IGNORE);
      std::int32_t index = -1;
      std::memcpy(&index, buffer.data(), sizeof index);
      if (index >= 0) deliver(index, buffer.substr(sizeof index));
      const std::int32_t task = take();
      PMPI_Send(&task, 1, MPI_INT32_T, status.MPI_SOURCE, kReplyTag, MPI_COMM_WORLD);
      if (task < 0) --active;
    }
  };
  if (!threads_) {
    dispatch();  // rank 0 only hands out the tasks
    return;
  }
  std::thread dispatcher(dispatch);
  for (std::int32_t index = take(); index >= 0; index = take()) {
    std::string result;
    try {
      result = work(index);
    } catch (const std::exception& e) {
      fail("work", &e);
    } catch (...) {
      fail("work", nullptr);
    }
    deliver(index, std::move(result));
  }
  dispatcher.join();
}

std::vector<std::vector<double>> MpiExecutor::map(int n, const Task& task) {
  const int ranks = world_.size(), rank = world_.rank();
  // Every rank must map the same batch (the program is deterministic); a mismatch is a defect.
  std::vector<int> sizes(static_cast<std::size_t>(ranks));
  MPI_Request request;
  PMPI_Iallgather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, MPI_COMM_WORLD, &request);
  polite_wait(request);
  for (int s : sizes)
    if (s != n) throw std::logic_error("MpiExecutor: the ranks mapped batches of different sizes");

  // This rank's tasks; a result's length, or −1 − (message length) for a task that threw.
  std::vector<double> lengths, values;
  for (int i = rank; i < n; i += ranks) {
    try {
      const std::vector<double> r = task(i);
      lengths.push_back(static_cast<double>(r.size()));
      values.insert(values.end(), r.begin(), r.end());
    } catch (const std::exception& e) {
      const std::string what = e.what();
      lengths.push_back(-1.0 - static_cast<double>(what.size()));
      for (char c : what) values.push_back(static_cast<double>(static_cast<unsigned char>(c)));
    }
  }
  std::vector<int> counts(static_cast<std::size_t>(ranks)), offsets(static_cast<std::size_t>(ranks));
  int total = 0;
  for (int r = 0; r < ranks; ++r) {
    counts[static_cast<std::size_t>(r)] = tasks_of(r, ranks, n);
    offsets[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::vector<double> all_lengths(static_cast<std::size_t>(total));
  PMPI_Iallgatherv(lengths.data(), static_cast<int>(lengths.size()), MPI_DOUBLE, all_lengths.data(),
                   counts.data(), offsets.data(), MPI_DOUBLE, MPI_COMM_WORLD, &request);
  polite_wait(request);
  auto size_of = [](double length) { return static_cast<int>(length < 0 ? -1.0 - length : length); };
  std::vector<int> value_counts(static_cast<std::size_t>(ranks)),
      value_offsets(static_cast<std::size_t>(ranks));
  int value_total = 0;
  for (int r = 0; r < ranks; ++r) {
    int c = 0;
    for (int j = 0; j < counts[static_cast<std::size_t>(r)]; ++j)
      c += size_of(all_lengths[static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)] + j)]);
    value_counts[static_cast<std::size_t>(r)] = c;
    value_offsets[static_cast<std::size_t>(r)] = value_total;
    value_total += c;
  }
  std::vector<double> all_values(static_cast<std::size_t>(value_total));
  PMPI_Iallgatherv(values.data(), static_cast<int>(values.size()), MPI_DOUBLE, all_values.data(),
                   value_counts.data(), value_offsets.data(), MPI_DOUBLE, MPI_COMM_WORLD, &request);
  polite_wait(request);

  // Task i is rank (i mod K)'s (i div K)-th: where its values start, then the results in task order
  // (the lowest-numbered failure is the one rethrown, as the Executor contract says).
  std::vector<std::size_t> start(static_cast<std::size_t>(std::max(n, 0)));
  std::vector<double> length_of(static_cast<std::size_t>(std::max(n, 0)));
  for (int r = 0; r < ranks; ++r) {
    std::size_t at = static_cast<std::size_t>(value_offsets[static_cast<std::size_t>(r)]);
    for (int j = 0; j < counts[static_cast<std::size_t>(r)]; ++j) {
      const std::size_t i = static_cast<std::size_t>(r + j * ranks);
      length_of[i] = all_lengths[static_cast<std::size_t>(offsets[static_cast<std::size_t>(r)] + j)];
      start[i] = at;
      at += static_cast<std::size_t>(size_of(length_of[i]));
    }
  }
  std::vector<std::vector<double>> out(static_cast<std::size_t>(std::max(n, 0)));
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t at = start[i], len = static_cast<std::size_t>(size_of(length_of[i]));
    if (length_of[i] < 0) {
      std::string what;
      for (std::size_t k = 0; k < len; ++k) what += static_cast<char>(static_cast<int>(all_values[at + k]));
      throw std::runtime_error("task " + std::to_string(i) + " (rank " +
                               std::to_string(static_cast<int>(i) % ranks) + "): " + what);
    }
    out[i].assign(all_values.begin() + static_cast<std::ptrdiff_t>(at),
                  all_values.begin() + static_cast<std::ptrdiff_t>(at + len));
  }
  return out;
}

}  // namespace bomhe::mpi
