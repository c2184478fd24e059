#pragma once
// NumPy <-> Eigen at the Python boundary. Users store signals as (samples x channels) arrays; the
// C++ Record stores channels x samples, column-major: the same memory as a C-contiguous
// (samples x channels) array, so a C-ordered input is read without a transpose and every output
// array is a view of the Eigen matrix that owns it (no copy).
//
// Every check throws InvalidInput naming the argument; the module turns it into ValueError.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include "bomhe/models/types.hpp"

namespace bomhe::python {

namespace py = pybind11;

// A real-valued array (float64, or an integer array converted to float64). Lists and scalars are
// converted; complex, object, string and boolean arrays, and arrays that are neither C- nor
// Fortran-contiguous, are rejected with "<name>: ...".
py::array_t<double> real_array(const py::handle& obj, const std::string& name);

// A matrix of exactly rows x cols (-1: any). A 1-D array is one row when rows == 1, else one column.
Mat matrix(const py::handle& obj, const std::string& name, int rows = -1, int cols = -1);
// A vector of size n (-1: any); a scalar is accepted when n == 1.
Vec vector(const py::handle& obj, const std::string& name, int n = -1);
// A covariance as the model files take it: a number s (s I), a vector (its diagonal) or an n x n
// matrix. SPD-ness is checked by the engine, with its own message.
Mat covariance(const py::handle& obj, const std::string& name, int n);
// A (samples x channels) signal, returned as channels x samples; a 1-D array is one channel.
// channels / samples: -1 for any.
Mat signal(const py::handle& obj, const std::string& name, int channels = -1, int samples = -1);

// Read-only views for Python. `owner` keeps the memory alive (the Python object holding the Eigen data).
py::array signal_view(const Mat& m, py::handle owner);  // (cols x rows), C-contiguous
py::array matrix_view(const Mat& m, py::handle owner);  // (rows x cols), Fortran-contiguous
py::array vector_view(const Vec& v, py::handle owner);

// Arrays that own a moved Eigen object (freed with the array).
py::array signal_array(Mat m);
py::array matrix_array(Mat m);
py::array vector_array(Vec v);

}  // namespace bomhe::python
