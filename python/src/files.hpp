#pragma once
// Arguments the Python functions share: paths (str or os.PathLike), records with the files they
// were read from (inputs of any later run that uses them, for the output rule of
// io/run_files.hpp), and integers and seeds checked with the CLI's ranges and messages
// (io/arguments.hpp).

#include <pybind11/pybind11.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bomhe/models/types.hpp"
#include "io/run_files.hpp"

namespace bomhe::python {

namespace py = pybind11;

// A str or os.PathLike as a path; nullopt for anything else.
std::optional<std::string> path_argument(const py::handle& obj);
// The path of an output ("path: ..." when it is not one).
std::string output_path_argument(const py::handle& obj);

// A bomhe.Record ("record: expected a Record, got ..." otherwise); a transposed or wrong argument is
// named by the Record constructor itself.
const Record& record_argument(const py::handle& obj);
// The files a Record was read from (empty for one made in Python).
std::vector<io::InputFile> sources_of(const py::handle& record);
void set_sources(const py::handle& record, const std::vector<io::InputFile>& files);

// An integer argument in [lo, hi] ("<name>: <v> not in range <lo> to <hi>", as the CLI's ranges;
// bool and float are refused, naming the argument).
long long int_argument(const py::handle& obj, const char* name, long long lo, long long hi);
// None -> nullopt; else an integer in 0..2^64-1 (the CLI's --seed rule and message).
std::optional<std::uint64_t> seed_argument(const py::handle& obj);

}  // namespace bomhe::python
