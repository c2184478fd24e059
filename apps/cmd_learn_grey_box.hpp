#pragma once
// bomhe learn with a grey-box spec ("system": "reactor", named free constants): the arguments
// `bomhe learn` parsed, and the run (engine/grey_box_learner.hpp; spec in io/learn_spec.hpp).

#include <string>

namespace bomhe::cli {

struct LearnArgs {
  std::string record, spec, output, checkpoint, columns;
  bool resume = false, quiet = false;
  int batch = 0, threads = 0, budget = 0;
  std::string seed;
};

// Runs the grey-box learner on `spec_text` (the spec file's content); returns the exit status.
int learn_grey_box(const LearnArgs& args, const std::string& spec_text);

}  // namespace bomhe::cli
