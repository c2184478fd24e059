#pragma once
// bomhe.learn with a grey-box spec ("system" or "model"): the GreyBoxLearner over a record, and
// GreyBoxLearnResult, the result file's content (python/src/grey_box.cpp).
#include <pybind11/pybind11.h>

#include <string>

#include "io/run_files.hpp"

namespace bomhe::python {
// spec_text: the spec's JSON text; source: its file (relative "model" paths are read from its
// directory) or "spec". The other arguments are bomhe.learn's, checked with the CLI's ranges.
pybind11::object learn_grey_box(const pybind11::object& record, const std::string& spec_text,
                                const std::string& source, const pybind11::object& progress,
                                const std::string& checkpoint, bool resume, const pybind11::object& batch,
                                const pybind11::object& threads, const pybind11::object& budget,
                                const pybind11::object& seed, const io::RunScope& run);
void bind_grey_box(pybind11::module_& mod);
}  // namespace bomhe::python
