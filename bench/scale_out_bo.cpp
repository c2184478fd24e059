// scale_out_bo: the Bayesian optimiser on an objective padded with a known delay, on the ranks of
// `mpirun -n K` (apps/mpi/mpi_world.hpp) or in one process, checking the scaling model of
// docs/scale-out.md:
//   wall(K) ≈ C · max(1, K / P) + rounds(K) · (delay + j),
// C the coordinator's time (GP updates and proposals: every rank computes them, so with K ranks on P
// idle cores they share the cores: max(1, K / P)), rounds(K) = Σ over the executor's map calls of ⌈n / K⌉, j
// the objective's own time. C and j come from the one-process run of the same settings (--reference-*). The
// delay sleeps, so oversubscribed ranks (K > P) wait without using a core, as ranks on their own nodes would.
// On a machine whose cores others use too, K / P is replaced by the measured slowdown s(K) of K ranks running
// the same CPU-bound loop at once against one (printed as "contention"); on idle cores s(K) = max(1, K / P).
// Run by bench/scale_out.sh; prints one line of key=value pairs (rank 0).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/test_functions.hpp"
#include "mpi/mpi_world.hpp"

namespace {

// Counts the rounds of evaluations the executor runs: ⌈n / K⌉ per map call.
class CountingExecutor final : public bomhe::Executor {
 public:
  explicit CountingExecutor(std::shared_ptr<bomhe::Executor> inner) : inner_(std::move(inner)) {}
  int width() const override { return inner_->width(); }
  std::vector<std::vector<double>> map(int n, const Task& task) override {
    rounds_ += (n + width() - 1) / width();
    return inner_->map(n, task);
  }
  int rounds() const { return rounds_; }

 private:
  std::shared_ptr<bomhe::Executor> inner_;
  int rounds_ = 0;
};

// A fixed CPU-bound loop (about 50 ms on one core): its time, with every rank running it at once.
double spin_seconds() {
  const auto start = std::chrono::steady_clock::now();
  volatile double sink = 0.0;
  double x = 1.0;
  for (int i = 0; i < 40000000; ++i) x = x * 0.9999999 + 1e-9;
  sink = x;
  (void)sink;
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double arg(int argc, char** argv, const std::string& name, double fallback) {
  for (int i = 1; i + 1 < argc; ++i)
    if (argv[i] == "--" + name) return std::atof(argv[i + 1]);
  return fallback;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace bomhe;
  std::unique_ptr<mpi::World> world;
  if (mpi::launched()) world = std::make_unique<mpi::World>(argc, argv);
  const int ranks = world ? world->size() : 1, rank = world ? world->rank() : 0;
  const double delay = arg(argc, argv, "delay-ms", 20) * 1e-3;
  const int cores = static_cast<int>(arg(argc, argv, "cores", 2));
  const double ref_coordinator = arg(argc, argv, "reference-coordinator", -1);
  const double ref_objective = arg(argc, argv, "reference-objective", 0);
  const double ref_spin = arg(argc, argv, "reference-spin", -1);
  if (world) world->barrier();
  const double spin = spin_seconds();
  if (world) world->barrier();

  BayesOptOptions o;
  o.budget = static_cast<int>(arg(argc, argv, "budget", 60));
  o.batch_size = static_cast<int>(arg(argc, argv, "batch", 8));
  o.seed = 3;
  std::shared_ptr<Executor> inner;
  if (ranks > 1)
    inner = std::make_shared<mpi::MpiExecutor>(*world);
  else
    inner = std::make_shared<ThreadExecutor>(1);
  auto counting = std::make_shared<CountingExecutor>(inner);
  o.executor = counting;
  const test_functions::TestProblem p = test_functions::hartmann6_problem();
  auto objective = [&](const Vec& x) {
    const auto start = std::chrono::steady_clock::now();
    const double v = p.f(x);
    std::this_thread::sleep_until(start + std::chrono::duration<double>(delay));
    return v;
  };
  const auto start = std::chrono::steady_clock::now();
  const BayesOptResult r = BayesianOptimizer(o).minimize(objective, p.lo, p.hi);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (rank == 0) {
    // This run's own split (on one process it is the reference): coordinator = wall − rounds of objective.
    const double objective_seconds = r.evaluation_seconds / static_cast<double>(r.history.size());
    const double coordinator = wall - counting->rounds() * objective_seconds;
    std::printf(
        "ranks=%d batch=%d budget=%d delay_ms=%g rounds=%d wall=%.4f coordinator=%.4f objective=%.5f "
        "spin=%.4f "
        "best=%.6f",
        ranks, o.batch_size, o.budget, delay * 1e3, counting->rounds(), wall, coordinator,
        objective_seconds - delay, spin, r.best_value);
    if (ref_coordinator >= 0) {
      const double idle = std::max(1.0, static_cast<double>(ranks) / cores);
      const double contention = ref_spin > 0 ? std::max(1.0, spin / ref_spin) : idle;
      const double rounds = counting->rounds() * (delay + ref_objective);
      const double predicted = ref_coordinator * contention + rounds;
      std::printf(" contention=%.2f predicted=%.4f error=%.3f idle_cores_prediction=%.4f", contention,
                  predicted, (wall - predicted) / predicted, ref_coordinator * idle + rounds);
    }
    std::printf("\n");
  }
  return 0;
}
