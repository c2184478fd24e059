#pragma once
// bomhe.identify and bomhe.validate (the CLI's `identify` and `validate` on the library's
// identify_model and validate_model).
#include <pybind11/pybind11.h>

namespace bomhe::python {
void bind_identify_validate(pybind11::module_& mod);
}
