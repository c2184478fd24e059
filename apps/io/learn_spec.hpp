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
//     "budget": 200, "seed": 1, "objective": "mhe-cost" | "likelihood", "refine": true,
//     "refine_starts": 5, "refine_evaluations": 0 (auto: 100 d^2), "threads": 1, "initial_points": -1,
//     "initial_theta": [[..], ..], "xi": 0.01, "log_transform": true,
//     "mae_states": [3, 5]        (1-based states for the reported MAE; default all),
//     "columns": {"t": "t_s", "u": ["u_V"], "y": ["y_V"], "x": [..]}  (the record's column names for
//                 each role, as `--columns`; a single name may be a string; --columns overrides) }
//
// Rows and columns of listed entries are 1-based, as in ModelParametrization::describe ("A(1,2)").

#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/model_parametrization.hpp"
#include "io/record_csv.hpp"

namespace bomhe::io {

enum class FreeSet { listed, nonzeros_of_A, all };

struct LearnSpec {
  std::shared_ptr<const LinearModel> base;
  FreeSet free_set = FreeSet::listed;
  std::vector<FreeEntry> free;  // FreeSet::listed: the entries (0-based rows/cols, as FreeEntry is)
  double lo = 0.0, hi = 1.0;    // bounds of nonzeros_of_A / all
  bool free_C = false;
  bool offset = false;
  double offset_lo = -10.0, offset_hi = 10.0;
  LearnerOptions options;       // options.mhe holds Q, R, P0, x0, horizon
  std::vector<int> mae_states;  // 0-based; empty = all
  ColumnMap columns;            // empty: the record's canonical names
};

LearnSpec parse_learn_spec(const std::string& text, const std::string& file);
LearnSpec read_learn_spec(const std::string& path);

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
  }
  if (spec.offset)
    for (int i = 0; i < base.nx(); ++i) free.push_back(FreeEntry{'c', i, 0, spec.offset_lo, spec.offset_hi});
  return ModelParametrization(base, std::move(free));
}

}  // namespace bomhe::io
