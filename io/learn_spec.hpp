#pragma once
// Learn specifications (JSON) for `bomhe learn`: which entries of (A, B, C, c) are free, the base
// model supplying the fixed ones, the MHE weights and the learner's settings.
//
//   { "base": {"A":..,"B":..,"C":..} | "model.json" (a path, relative to the spec's directory),
//     "free": "nonzeros_of_A" | "all" | [{"matrix":"A","row":1,"col":2,"lo":0,"hi":5}, ..],
//     "bounds": [lo, hi]          (for "nonzeros_of_A"/"all"; the default lo/hi of listed entries),
//     "free_C": false             ("all" only: C free as well),
//     "offset": false, "offset_bounds": [-10, 10]   (learn the offset c as well),
//     "Q", "R", "P0", "x0", "horizon"   (override those of the base),
//     "budget": 200, "seed": 1, "objective": "mhe-cost" | "likelihood" | "prediction-error" | "simulation"
//     (the last two: engine/prediction_error.hpp; "prediction-error" adds the predictor gain K, nx x ny,
//     to θ, started from the identified Kalman gain, else from the steady-state gain of Q, R; both run
//     Levenberg–Marquardt from the start, without the BO phase), "refine": true,
//     "refine_starts": 5, "refine_evaluations": 0 (auto: 100 d^2), "batch": 1 (proposals per BO
//     iteration: with the seed it fixes the result), "threads": 1 (evaluations at once: only the
//     speed), "initial_points": -1, "initial_theta": [[..], ..], "xi": 0.01, "log_transform": true,
//     "mae_states": [3, 5]        (1-based states for the reported MAE; default all),
//     "columns": {"t": "t_s", "u": ["u_V"], "y": ["y_V"], "x": [..]}  (the record's column names for
//                 each role, as `--columns`; a single name may be a string; --columns overrides),
//     "refine_method": "lbfgs" | "bobyqa", "stability_margin": 1e-3, "allow_unstable": false,
//     "learn_noise": false, "noise_bounds": [lo, hi] (log-variances; default log v ± ln 1e4 per entry,
//                  R's lower bound raised to log(0.01 (C P0 Cᵀ + R)_ii), the start's innovation variance),
//     "initial": "none" | "base" (θ of the base model first in the design) | "subspace" (with
//                "observable-canonical": a model identified from the record by subspace identification,
//                in canonical form, replaces the base, with its Q, R, x0 and steady-state P0),
//     "box": "given" | "around-initial", "box_width": 0.5 (100 with "prediction-error" and "simulation") }
//
// "free": "observable-canonical" converts the base to the observable canonical form
// (engine/canonical_start.hpp, docs/identification.md); its α entries, all of B (and c with "offset") are
// free. Q, P0 and x0 (spec or base) are read in the base's coordinates and transformed with it (z = T x). Its
// box is "bounds" when given, else around the base ("box": "around-initial" is then implied).
// "around-initial": every entry's box is θ0 ± box_width · max(|θ0_i|, 0.1 · mean |θ0| of its
// matrix, 1e-2), θ0 the base model's θ.
//
// Rows and columns of listed entries are 1-based, as in ModelParametrization::describe ("A(1,2)").

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/engine/model_parametrization.hpp"
#include "io/json_fields.hpp"
#include "io/record_csv.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::io {

enum class FreeSet { listed, nonzeros_of_A, all, observable_canonical };

struct LearnSpec {
  std::shared_ptr<const LinearModel> base;
  FreeSet free_set = FreeSet::listed;
  std::vector<FreeEntry> free;  // FreeSet::listed: the entries (0-based rows/cols, as FreeEntry is)
  double lo = 0.0, hi = 1.0;    // bounds of nonzeros_of_A / all
  bool free_C = false;
  bool offset = false;
  double offset_lo = -10.0, offset_hi = 10.0;
  LearnerOptions options;                             // options.mhe holds Q, R, P0, x0, horizon
  std::vector<int> mae_states;                        // 0-based; empty = all
  ColumnMap columns;                                  // empty: the record's canonical names
  std::vector<std::pair<int, int>> canonical_free_A;  // observable_canonical: the α entries of A
  std::vector<int> canonical_indices;                 // and the observability indices
  bool learn_noise = false;
  bool noise_bounds_given = false;
  double noise_lo = 0.0, noise_hi = 0.0;
  bool initial_base = false;
  bool initial_subspace = false;  // "initial": "subspace" (done by the caller: see cmd_learn.cpp)
  bool box_around_initial = false;
  double box_width = 0.5;  // 100 for the prediction-error and simulation objectives unless given
  bool box_width_given = false;
};

LearnSpec parse_learn_spec(const std::string& text, const std::string& file);
LearnSpec read_learn_spec(const std::string& path);

// Grey-box specs (docs/learning-from-data.md): a built-in parametrised system with named free constants in
// place of "base" (engine/grey_box_learner.hpp):
//
//   { "system": "reactor",
//     "free": {"k1": [lo, hi], "k2": [lo, hi]}  (free constants and their boxes; the others keep
//              system's values; the reactor's names: "k1", "km1", "k2", "km2"),
//     "Q", "R", "P0", "x0", "horizon"  (default: the system's estimator settings),
//     "state_bounds": true  (the system's state bounds, c >= 0 for the reactor; false: none),
//     "budget": 40, "seed": 1, "refine": true, "refine_starts": 3, "refine_evaluations": 0 (auto:
//     100 d^2, an upper bound), "batch": 1, "threads": 1, "initial_points": -1, "initial_theta": [[..], ..]
//     (θ in the order of the system's names), "xi": 0.01, "log_transform": true,
//     "hessian_step": 1e-3 (fraction of each box width), "mae_states", "columns", "description" }
//
// θ holds the free constants in the order of the system's names, whatever the order in "free".
//
// In place of "system", any symbolic model file (symbolic_model_json.hpp) and its named "parameters":
//
//   { "model": "plant.json" (a path relative to the spec's directory) | {the file's object inline},
//     "free": {"a1": [lo, hi], ..}  (names from the model's "parameters"; the others keep the file's values),
//     "Q", "R", "P0", "x0", "horizon"  (default: the model file's; Q, R and P0 must be given in one of them),
//     "state_bounds": true  (the file's x_lo / x_hi; false: none), and the search settings above }
//
// θ then holds the free constants in the order of the file's "parameters"; `system` is the file's stem.
struct GreyBoxSpec {
  std::string system;                             // the built-in system, or the model file's stem
  std::shared_ptr<const SymbolicModel> symbolic;  // "model": the file's model at its own values
  ModelFamily family;                             // the system's parametrised form
  std::vector<FreeParameter> free;                // in the family's order
  GreyBoxOptions options;                         // options.mhe: Q, R, P0, x0, horizon, state bounds
  std::vector<int> mae_states;                    // 0-based; empty = all
  ColumnMap columns;
  GreyBoxParametrization parametrization() const;
};

// What `bomhe learn` and the Python learn() check before a grey-box run (the CLI's messages): the record
// fits the model and has an observed output, the horizon suits the record, every "initial_theta"
// point lies in its box. record_file names the record in the messages.
void check_grey_box_learn(const GreyBoxSpec& spec, const Record& record, const std::string& record_file,
                          const std::string& file);

// True when the spec text is a JSON object with a "system" or "model" member (a grey-box spec); false for
// anything else (parse_learn_spec then reports what is wrong).
bool is_grey_box_spec(const std::string& text);
// The parametrised families grey-box learning knows, by system name (in.fail names "system" else).
ModelFamily grey_box_family(const JsonFields& in, const std::string& system);
GreyBoxSpec parse_grey_box_spec(const std::string& text, const std::string& file);

// The parametrization the spec describes. Defined inline: it is the only part of the spec that
// needs the engine's ModelParametrization, so the file readers can be linked without the engine.
inline ModelParametrization make_parametrization(const LearnSpec& spec) {
  const LinearModel& base = *spec.base;
  std::vector<FreeEntry> free;
  switch (spec.free_set) {
    case FreeSet::nonzeros_of_A:
      free = ModelParametrization::nonzeros_of_A(base, spec.lo, spec.hi).free_entries();
      break;
    case FreeSet::all:
      free = ModelParametrization::general(base.nx(), base.nu(), base.C(), spec.lo, spec.hi, spec.free_C)
                 .free_entries();
      break;
    case FreeSet::listed:
      free = spec.free;
      break;
    case FreeSet::observable_canonical:
      for (const auto& rc : spec.canonical_free_A)
        free.push_back({'A', rc.first, rc.second, spec.lo, spec.hi});
      for (int i = 0; i < base.nx(); ++i)
        for (int j = 0; j < base.nu(); ++j) free.push_back({'B', i, j, spec.lo, spec.hi});
      for (int i = 0; i < base.ny(); ++i)  // an output without a block of its own
        if (spec.canonical_indices[static_cast<std::size_t>(i)] == 0)
          for (int j = 0; j < base.nx(); ++j)
            if (base.C()(i, j) != 0.0) free.push_back({'C', i, j, spec.lo, spec.hi});
      break;
  }
  if (spec.offset)
    for (int i = 0; i < base.nx(); ++i) free.push_back(FreeEntry{'c', i, 0, spec.offset_lo, spec.offset_hi});
  const MheOptions& mhe = spec.options.mhe;
  if (spec.learn_noise) {
    const double spread = std::log(1e4);
    for (int i = 0; i < base.nx(); ++i) {
      const double v = std::log(mhe.Q(i, i));
      free.push_back({'Q', i, 0, spec.noise_bounds_given ? spec.noise_lo : v - spread,
                      spec.noise_bounds_given ? spec.noise_hi : v + spread});
    }
    // R's floor (docs/learning-from-data.md, "Learning the noise"): a hundredth of the start's
    // innovation variance S_ii = (C P0 Cᵀ + R)_ii, so that no fast state can take the measurement
    // noise over (R → 0, C x̂ = y); the start itself stays inside.
    const bool have_P0 = mhe.P0.rows() == base.nx() && mhe.P0.cols() == base.nx();
    for (int i = 0; i < base.ny(); ++i) {
      const double v = std::log(mhe.R(i, i));
      double lo = v - spread;
      if (have_P0) {
        const double S = base.C().row(i).dot(mhe.P0 * base.C().row(i).transpose()) + mhe.R(i, i);
        if (S > 0.0 && std::isfinite(S)) lo = std::max(lo, std::min(v, std::log(1e-2 * S)));
      }
      free.push_back({'R', i, 0, spec.noise_bounds_given ? spec.noise_lo : lo,
                      spec.noise_bounds_given ? spec.noise_hi : v + spread});
    }
  }
  if (spec.options.objective == LearnObjective::prediction_error) {
    // The predictor gain K of the innovation form, around its start (prepare_learn): the box only
    // keeps the search finite; A − K C's stability is what bounds K.
    const Mat K0 = spec.options.gain.size() ? spec.options.gain : Mat::Zero(base.nx(), base.ny());
    const double scale = std::max(K0.size() ? K0.cwiseAbs().maxCoeff() : 0.0, 1.0);
    for (int i = 0; i < base.nx(); ++i)
      for (int j = 0; j < base.ny(); ++j)
        free.push_back({'K', i, j, K0(i, j) - 100.0 * scale, K0(i, j) + 100.0 * scale});
  }
  ModelParametrization param(base, std::move(free));
  return spec.box_around_initial ? param.around_base(spec.box_width, &mhe.Q, &mhe.R, &spec.options.gain)
                                 : param;
}

// The spec's initial design: θ of the base model first when "initial": "base", then the listed points.
inline void add_initial_design(const LearnSpec& spec, const ModelParametrization& param,
                               LearnerOptions& options) {
  if (!spec.initial_base) return;
  const Vec theta0 = param.theta(*spec.base, &options.mhe.Q, &options.mhe.R, &options.gain);
  for (int i = 0; i < param.dimension(); ++i)
    if (!(theta0[i] >= param.lower()[i] && theta0[i] <= param.upper()[i]))
      throw InvalidInput("learn spec: \"initial\": \"base\": the base model's " + param.describe(i) + " = " +
                         std::to_string(theta0[i]) +
                         " lies outside its bounds (use \"box\": \"around-initial\")");
  options.initial_theta.insert(options.initial_theta.begin(), theta0);
}

// What `bomhe learn` and the Python learn() run from a spec and its record: with "initial":
// "subspace" the base, Q, R, P0 and x0 replaced by the identified model in canonical form
// (identify_learner_start, engine/subspace_start.hpp), then the spec's options, the
// parametrisation, and the initial design (add_initial_design). notes: for the user (the block
// rows chosen, the identification's warnings). Callers apply their overrides (batch, threads, budget,
// seed, checkpoint) to `options` afterwards. A spec that frees nothing (`"nonzeros_of_A"` on an A
// of zeros) or an initial point outside the box is a FileError naming `file` and the field.
struct LearnSetup {
  ModelParametrization param;
  LearnerOptions options;
  std::vector<std::string> notes;
};
LearnSetup prepare_learn(LearnSpec& spec, const Record& record, const std::string& file);

}  // namespace bomhe::io
