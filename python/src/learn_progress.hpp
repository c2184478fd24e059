#pragma once
// The progress callback of bomhe.learn, one for the linear and the grey-box learner: each report
// goes to the user's callable (if any) as a dict, with the GIL held. The first Python error
// (KeyboardInterrupt from the signal check, or anything the callable raised) is kept in `error` and
// stops the learner by LearnInterrupted; later reports throw at once.

#include <pybind11/pybind11.h>

#include <functional>
#include <stdexcept>

#include "bomhe/engine/learner_options.hpp"
#include "convert.hpp"
#include "python_model.hpp"

namespace bomhe::python {

struct LearnInterrupted : std::runtime_error {
  LearnInterrupted() : std::runtime_error("learning interrupted from Python") {}
};

// `error` and `progress` must outlive the learner's run.
inline std::function<void(const LearnEvaluation&, double)> learn_progress(CallbackError& error,
                                                                          const pybind11::object& progress,
                                                                          int budget) {
  namespace py = pybind11;
  using namespace pybind11::literals;
  return [&error, &progress, budget](const LearnEvaluation& e, double best) {
    if (error.set()) throw LearnInterrupted();
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!progress.is_none())
        progress(py::dict("iteration"_a = e.iteration, "budget"_a = budget, "theta"_a = vector_array(e.theta),
                          "value"_a = e.value, "finite"_a = e.finite, "best"_a = best,
                          "refinement"_a = e.refinement, "seconds"_a = e.evaluation_seconds));
    } catch (py::error_already_set& err) {
      error.store(std::move(err));
      throw LearnInterrupted();
    }
  };
}

}  // namespace bomhe::python
