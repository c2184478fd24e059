#include "bomhe/solvers/window/ipopt_window_solver.hpp"

#include <array>
#include <cmath>
#include <map>
#include <mutex>
#include <utility>
#include <vector>

#include "coin/IpIpoptApplication.hpp"
#include "coin/IpSolveStatistics.hpp"
#include "solvers/window/window_nlp.hpp"

namespace bomhe {

const char* ipopt_status_name(int status) {
  switch (static_cast<Ipopt::ApplicationReturnStatus>(status)) {
    case Ipopt::Solve_Succeeded:
      return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates:
      return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop:
      return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed:
      return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option:
      return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory:
      return "Insufficient_Memory";
    case Ipopt::Internal_Error:
      return "Internal_Error";
  }
  return "unknown Ipopt status";
}

namespace {

// Serialises all use of Ipopt 3.11 + MUMPS across solver objects (see the header). Recursive: a
// model evaluated inside a window may itself run an estimator (a Python model calling
// bomhe.estimate), whose solver is made, used and destroyed on the same thread while the outer
// solve waits in its callback — serial use, which Ipopt allows; with a plain mutex it would wait
// for itself.
std::recursive_mutex& ipopt_mutex() {
  static std::recursive_mutex m;
  return m;
}

// Ipopt's default nlp_{lower,upper}_bound_inf, set explicitly below: a bound beyond it is "none".
constexpr double kBoundInf = 1e19;

// What Ipopt 3.11 fixes when it first sees a problem and reuses under warm_start_same_structure:
// the dimensions, which variables have a finite lower / upper bound, and which are fixed
// (lo == hi, removed as parameters with their value). Equal keys allow ReOptimizeTNLP.
std::vector<double> structure_key(const WindowProblem& p, int length, int nx) {
  std::vector<double> key{static_cast<double>(length), static_cast<double>(nx)};
  auto add = [&](const Vec& lo, const Vec& hi) {
    for (Eigen::Index i = 0; i < lo.size(); ++i) {
      const bool fixed = lo[i] == hi[i];
      key.push_back((lo[i] > -kBoundInf ? 1.0 : 0.0) + (hi[i] < kBoundInf ? 2.0 : 0.0) + (fixed ? 4.0 : 0.0));
      if (fixed) key.push_back(lo[i]);
    }
    key.push_back(-1.0);  // separates the x and w parts
  };
  add(p.bounds.x_lo, p.bounds.x_hi);
  add(p.bounds.w_lo, p.bounds.w_hi);
  return key;
}

// x_prior propagated through f with w = 0, the start without a guess; x_prior everywhere if the
// propagation leaves the finite numbers (an unstable nonlinear model) or the model throws.
void default_start(const WindowProblem& p, const detail::WindowStructure& s, Vec& z) {
  z.setZero(s.n);
  const Model& model = *p.model;
  Vec x = p.x_prior;
  Vec u(model.nu());
  bool ok = true;
  try {
    for (int j = 0; j < s.length; ++j) {
      z.segment(s.x_offset(j), s.nx) = x;
      if (j + 1 < s.length) {
        if (model.nu() > 0) u = p.u->col(p.s + j);
        x = model.f(x, u);
        if (!x.allFinite()) {
          ok = false;
          break;
        }
      }
    }
  } catch (...) {
    ok = false;
  }
  if (!ok) {
    z.setZero(s.n);
    for (int j = 0; j < s.length; ++j) z.segment(s.x_offset(j), s.nx) = p.x_prior;
  }
}

bool usable_guess(const WindowSolution* g, int nx, int length) {
  return g != nullptr && g->x.rows() == nx && g->x.cols() == length && g->w.rows() == nx &&
         g->w.cols() == length - 1 && g->x.allFinite() && g->w.allFinite();
}

bool usable_multipliers(const WindowSolution& g, const detail::WindowStructure& s) {
  auto fits = [](const Vec& v, int n) { return (v.size() == n || v.size() == 0) && v.allFinite(); };
  return g.lambda.size() == s.m && g.lambda.allFinite() && fits(g.z_lo, s.n) && fits(g.z_hi, s.n);
}

}  // namespace

struct IpoptWindowSolver::Impl {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<detail::WindowNlp> nlp;
  std::map<std::pair<int, int>, detail::WindowStructure> structures;  // by (length, nx)
  std::vector<double> last_key;
  bool can_reoptimize = false;
  Counters counters;
  std::array<bool, 4> last_flags{};  // warm, reoptimize, jac_c_constant, hessian_constant last set
  bool flags_valid = false;

  ~Impl() {
    // Destroying the application destroys its MUMPS instance: under the lock as well.
    std::lock_guard<std::recursive_mutex> lock(ipopt_mutex());
    app = Ipopt::SmartPtr<Ipopt::IpoptApplication>();
    nlp = Ipopt::SmartPtr<detail::WindowNlp>();
  }

  void set(const std::string& name, const std::string& value) {
    if (!app->Options()->SetStringValue(name, value))
      throw InvalidInput("Ipopt option " + name + ": value \"" + value + "\" rejected");
  }
  void set(const std::string& name, double value) {
    if (!app->Options()->SetNumericValue(name, value))
      throw InvalidInput("Ipopt option " + name + ": value " + std::to_string(value) + " rejected");
  }
  void set(const std::string& name, int value) {
    if (!app->Options()->SetIntegerValue(name, value))
      throw InvalidInput("Ipopt option " + name + ": value " + std::to_string(value) + " rejected");
  }
};

IpoptWindowSolver::IpoptWindowSolver(IpoptOptions options)
    : options_(std::move(options)), impl_(std::make_unique<Impl>()) {
  const IpoptOptions& o = options_;
  if (!(o.tol > 0.0)) throw InvalidInput("IpoptOptions.tol must be > 0");
  if (!(o.acceptable_tol > 0.0)) throw InvalidInput("IpoptOptions.acceptable_tol must be > 0");
  if (o.max_iter < 0) throw InvalidInput("IpoptOptions.max_iter must be >= 0");
  if (o.print_level < 0 || o.print_level > 12)
    throw InvalidInput("IpoptOptions.print_level must be in 0..12");
  if (o.mu_strategy != "adaptive" && o.mu_strategy != "monotone")
    throw InvalidInput("IpoptOptions.mu_strategy must be \"adaptive\" or \"monotone\", got \"" +
                       o.mu_strategy + "\"");
  if (!(o.warm_start_mu_init > 0.0)) throw InvalidInput("IpoptOptions.warm_start_mu_init must be > 0");

  std::lock_guard<std::recursive_mutex> lock(ipopt_mutex());
  Impl& im = *impl_;
  // Without a console journal nothing reaches stdout at print level 0; "sb" drops the banner
  // when a journal is there.
  im.app = new Ipopt::IpoptApplication(/*create_console_out=*/o.print_level > 0);
  im.set("sb", std::string("yes"));
  im.set("print_level", o.print_level);
  im.set("linear_solver", std::string("mumps"));  // ma27/ma57/ma97 exit(1) without HSL
  im.set("tol", o.tol);
  im.set("acceptable_tol", o.acceptable_tol);
  im.set("max_iter", o.max_iter);
  im.set("mu_strategy", o.mu_strategy);
  im.set("nlp_lower_bound_inf", -kBoundInf);
  im.set("nlp_upper_bound_inf", kBoundInf);
  // Ipopt relaxes bounds by 1e-8 relative and clips the result back afterwards, which would break
  // the dynamics x_{k+1} = f(x_k, u_k) + w_k by that much at active bounds: keep the bounds exact.
  im.set("bound_relax_factor", 0.0);
  // Belt and braces with WindowNlp's own finiteness checks: NaN derivatives must never reach MUMPS.
  im.set("check_derivatives_for_naninf", std::string("yes"));
  // A warm start from the previous (shifted) solution is close to optimal: keep it where it is.
  im.set("warm_start_bound_push", 1e-9);
  im.set("warm_start_bound_frac", 1e-9);
  im.set("warm_start_slack_bound_push", 1e-9);
  im.set("warm_start_slack_bound_frac", 1e-9);
  im.set("warm_start_mult_bound_push", 1e-9);
  // MUMPS' working space: Ipopt's default reserves 1000 % above MUMPS' estimate, tens of MB per
  // window that are allocated and touched on every factorisation; Ipopt's MUMPS interface doubles
  // the percentage and refactorises when MUMPS reports it short (INFO(1) = -9), so a small value is
  // safe.
  im.set("mumps_mem_percent", 10);
  // Initialize("") skips reading an ipopt.opt that may lie in the working directory.
  if (im.app->Initialize(std::string()) != Ipopt::Solve_Succeeded)
    throw InvalidInput("Ipopt initialisation failed (options rejected)");
  im.nlp = new detail::WindowNlp();
}

IpoptWindowSolver::~IpoptWindowSolver() = default;

const IpoptWindowSolver::Counters& IpoptWindowSolver::counters() const { return impl_->counters; }

void IpoptWindowSolver::solve_window(const WindowProblem& problem, const WindowSolution* guess,
                                     WindowSolution& out) {
  detail::validate_window(problem);
  Impl& im = *impl_;
  const int length = problem.length();
  const int nx = problem.model->nx();

  auto it = im.structures.find({length, nx});
  if (it == im.structures.end()) {
    it = im.structures.emplace(std::make_pair(length, nx), detail::WindowStructure::build(length, nx)).first;
    ++im.counters.structures_built;
  }
  const detail::WindowStructure& st = it->second;
  detail::WindowNlp& nlp = *im.nlp;
  nlp.bind(problem, st);

  detail::WindowNlp::Start& start = nlp.start();
  const bool have_guess = usable_guess(guess, nx, length);
  if (have_guess)
    detail::pack_window(st, guess->x, guess->w, start.z);
  else
    default_start(problem, st, start.z);
  const bool warm = options_.warm_start && have_guess && usable_multipliers(*guess, st);
  if (warm) {
    start.lambda = guess->lambda;
    start.z_lo = guess->z_lo;
    start.z_hi = guess->z_hi;
  } else {
    start.lambda.resize(0);
    start.z_lo.resize(0);
    start.z_hi.resize(0);
  }

  std::vector<double> key = structure_key(problem, length, nx);
  const bool reoptimize = im.can_reoptimize && key == im.last_key;
  const bool linear = problem.model->as_linear() != nullptr;
  // Per-solve options are passed to Ipopt only when they change (each SetValue is a registry
  // look-up and validation); the rest were set once in the constructor.
  const std::array<bool, 4> flags{warm, reoptimize, linear, linear && !reoptimize};
  const bool changed = !im.flags_valid || flags != im.last_flags;
  if (changed) {
    im.set("warm_start_init_point", std::string(warm ? "yes" : "no"));
    im.set("mu_init", warm ? options_.warm_start_mu_init : 0.1);
    im.set("warm_start_same_structure", std::string(reoptimize ? "yes" : "no"));
    // Linear f and h: affine constraints and a quadratic objective, so Ipopt may evaluate the
    // Jacobian and the Hessian once per solve. Ipopt 3.11 drops its cached constant Jacobian on every
    // Optimize/ReOptimize call but keeps the constant Hessian across ReOptimizeTNLP, which would
    // reuse the previous window's Hessian (another prior weight, measurement pattern or model), so
    // hessian_constant is set only for a fresh OptimizeTNLP. Tests change model and weights
    // between ReOptimize calls and compare with a dense solve.
    im.set("jac_c_constant", std::string(linear ? "yes" : "no"));
    im.set("hessian_constant", std::string(linear && !reoptimize ? "yes" : "no"));
    im.last_flags = flags;
    im.flags_valid = true;
  }

  nlp.clear_result();
  Ipopt::ApplicationReturnStatus status = Ipopt::Internal_Error;
  int iterations = 0;
  {
    std::lock_guard<std::recursive_mutex> lock(ipopt_mutex());
    try {
      const Ipopt::SmartPtr<Ipopt::TNLP> tnlp = Ipopt::GetRawPtr(im.nlp);
      status = reoptimize ? im.app->ReOptimizeTNLP(tnlp) : im.app->OptimizeTNLP(tnlp);
      const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = im.app->Statistics();
      if (Ipopt::IsValid(stats)) iterations = stats->IterationCount();
    } catch (...) {
      status = Ipopt::NonIpopt_Exception_Thrown;
    }
  }
  ++im.counters.solves;
  ++(reoptimize ? im.counters.reoptimize_calls : im.counters.optimize_calls);

  const detail::WindowNlp::Result& res = nlp.result();
  // After a problem-level failure (statuses below Maximum_CpuTime_Exceeded: invalid problem,
  // exceptions, memory) Ipopt's retained structures are not trusted for a ReOptimize.
  im.can_reoptimize = res.finalized && status >= Ipopt::Maximum_CpuTime_Exceeded;
  im.last_key = std::move(key);

  if (res.finalized && res.z.size() == st.n) {
    detail::unpack_window(st, res.z, out.x, out.w);
    out.cost = res.objective;
    out.lambda = res.lambda;
    out.z_lo = res.z_lo;
    out.z_hi = res.z_hi;
  } else {
    detail::unpack_window(st, start.z, out.x, out.w);
    try {
      out.cost = nlp.objective(start.z);
    } catch (...) {
      out.cost = std::nan("");
    }
    out.lambda.setZero(st.m);
    out.z_lo.setZero(st.n);
    out.z_hi.setZero(st.n);
  }
  out.status = static_cast<int>(status);
  out.success = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  out.iterations = iterations;
  if (!out.success) out.reason = ipopt_status_name(out.status);
}

}  // namespace bomhe
