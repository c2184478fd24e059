#pragma once
// bomhe.sym's expressions and SymbolicModel (python/src/symbolic.cpp).
#include <pybind11/pybind11.h>

namespace bomhe::python {
void bind_symbolic(pybind11::module_& mod);
}
