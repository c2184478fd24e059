#pragma once
// bomhe.fleet: the `bomhe fleet` job (io/fleet.hpp) in this process: the same rows, files, resume,
// summary and progress lines as the command; no MPI.
#include <pybind11/pybind11.h>

namespace bomhe::python {
void bind_fleet(pybind11::module_& mod);
}
