#include "ranks.hpp"

#include <cstdlib>
#include <iostream>

#if BOMHE_HAVE_MPI
#include "mpi/mpi_world.hpp"
#endif

namespace bomhe::cli {

namespace {
#if BOMHE_HAVE_MPI
std::unique_ptr<mpi::World> g_world;
std::shared_ptr<Executor> g_executor;
#endif
}  // namespace

RanksScope::RanksScope([[maybe_unused]] int& argc, [[maybe_unused]] char**& argv) {
#if BOMHE_HAVE_MPI
  if (mpi::launched()) {
    g_world = std::make_unique<mpi::World>(argc, argv);
    if (g_world->size() > 1) g_executor = std::make_shared<mpi::MpiExecutor>(*g_world);
  }
#endif
}

RanksScope::~RanksScope() {
#if BOMHE_HAVE_MPI
  g_executor.reset();
  g_world.reset();
#endif
}

Ranks& ranks() {
  static Ranks r;
  return r;
}

int Ranks::rank() const {
#if BOMHE_HAVE_MPI
  if (g_world) return g_world->rank();
#endif
  return 0;
}

int Ranks::size() const {
#if BOMHE_HAVE_MPI
  if (g_world) return g_world->size();
#endif
  return 1;
}

std::shared_ptr<Executor> Ranks::executor() const {
#if BOMHE_HAVE_MPI
  return g_executor;
#else
  return nullptr;
#endif
}

void Ranks::share(const std::vector<int>& order, const std::function<std::string(int)>& work,
                  const std::function<void(int, std::string&&)>& done) const {
#if BOMHE_HAVE_MPI
  if (g_world && g_world->size() > 1) return g_world->share_dynamically(order, work, done);
#endif
  for (int i : order) done(i, work(i));
}

void Ranks::barrier() const {
#if BOMHE_HAVE_MPI
  if (g_world) g_world->barrier();
#endif
}

void Ranks::abort(int status) const {
#if BOMHE_HAVE_MPI
  if (g_world && g_world->size() > 1) g_world->abort(status);
#endif
  std::cerr.flush();
  std::exit(status);
}

}  // namespace bomhe::cli
