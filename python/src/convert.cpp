#include "convert.hpp"

#include <memory>

namespace bomhe::python {

namespace {

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

[[noreturn]] void fail(const std::string& name, const std::string& problem) {
  throw InvalidInput(name + ": " + problem);
}

template <class T>
py::array owning(T&& value, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides) {
  auto* heap = new std::decay_t<T>(std::forward<T>(value));
  py::capsule free_when_done(heap, [](void* p) { delete static_cast<std::decay_t<T>*>(p); });
  return py::array(py::dtype::of<double>(), std::move(shape), std::move(strides), heap->data(),
                   free_when_done);
}

constexpr py::ssize_t kD = sizeof(double);

}  // namespace

py::array_t<double> real_array(const py::handle& obj, const std::string& name) {
  if (obj.is_none()) fail(name, "missing (None)");
  py::array a;
  if (py::isinstance<py::array>(obj)) {
    a = py::reinterpret_borrow<py::array>(obj);
    if (!(a.flags() & (py::array::c_style | py::array::f_style)))
      fail(name, "array is not contiguous (numpy.ascontiguousarray(" + name + ") makes a contiguous copy)");
  } else {
    try {
      a = py::array::ensure(obj);
    } catch (const py::error_already_set&) {
    }
    if (!a) fail(name, "expected a NumPy array or a number, got " + std::string(py::str(py::type::of(obj))));
  }
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    fail(name, "expected real numbers (float64), got dtype " + std::string(py::str(a.dtype())));
  if (kind == 'f' && a.itemsize() != 8 && a.itemsize() != 4)
    fail(name, "expected float64, got dtype " + std::string(py::str(a.dtype())));
  if (kind == 'f' && a.itemsize() == 8) return py::reinterpret_borrow<py::array_t<double>>(a);
  return py::array_t<double>::ensure(a);  // integers / float32 converted (a copy)
}

Mat matrix(const py::handle& obj, const std::string& name, int rows, int cols) {
  const py::array_t<double> a = real_array(obj, name);
  if (a.ndim() > 2) fail(name, "expected a 2-D array, got shape " + shape_of(a));
  Eigen::Index r, c;
  if (a.ndim() == 2) {
    r = a.shape(0);
    c = a.shape(1);
  } else if (a.ndim() == 1) {
    r = rows == 1 ? 1 : a.shape(0);
    c = rows == 1 ? a.shape(0) : 1;
  } else {
    r = c = 1;
  }
  if ((rows >= 0 && r != rows) || (cols >= 0 && c != cols))
    fail(name, "expected shape (" + (rows >= 0 ? std::to_string(rows) : std::string("n")) + ", " +
                   (cols >= 0 ? std::to_string(cols) : std::string("m")) + "), got " + shape_of(a));
  Mat m(r, c);
  const double* d = a.data();
  const bool fortran = a.ndim() == 2 && !(a.flags() & py::array::c_style);
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index j = 0; j < c; ++j) m(i, j) = fortran ? d[i + j * r] : d[i * c + j];
  return m;
}

Vec vector(const py::handle& obj, const std::string& name, int n) {
  const py::array_t<double> a = real_array(obj, name);
  if (a.ndim() > 1 || (a.ndim() == 0 && n != 1))
    fail(name, "expected a 1-D array" + (n >= 0 ? " of length " + std::to_string(n) : std::string()) +
                   ", got shape " + shape_of(a));
  const Eigen::Index size = a.ndim() == 0 ? 1 : a.shape(0);
  if (n >= 0 && size != n) fail(name, "expected length " + std::to_string(n) + ", got shape " + shape_of(a));
  return Eigen::Map<const Vec>(a.data(), size);
}

Mat covariance(const py::handle& obj, const std::string& name, int n) {
  const py::array_t<double> a = real_array(obj, name);
  if (a.ndim() == 0) return a.data()[0] * Mat::Identity(n, n);
  if (a.ndim() == 1) return vector(obj, name, n).asDiagonal();
  return matrix(obj, name, n, n);
}

Mat signal(const py::handle& obj, const std::string& name, int channels, int samples) {
  const py::array_t<double> a = real_array(obj, name);
  if (a.ndim() == 0 || a.ndim() > 2)
    fail(name, "expected a (samples x channels) array, got shape " + shape_of(a));
  const Eigen::Index T = a.shape(0), k = a.ndim() == 2 ? a.shape(1) : 1;
  if (samples >= 0 && T != samples)
    fail(name, "expected " + std::to_string(samples) + " samples (rows), got shape " + shape_of(a) +
                   (a.ndim() == 2 && a.shape(1) == samples
                        ? " (transposed? signals are (samples x channels): give " + name + ".T)"
                        : std::string()));
  if (channels >= 0 && k != channels)
    fail(name, "expected " + std::to_string(channels) + " channels (columns), got shape " + shape_of(a));
  if (a.ndim() == 1 || (a.flags() & py::array::c_style)) return Eigen::Map<const Mat>(a.data(), k, T);
  return Eigen::Map<const Mat>(a.data(), T, k).transpose();  // Fortran order: one transpose copy
}

// Views are read-only: the C++ objects behind them are immutable (and may be read by C++ code
// running without the GIL); copy() gives a writable array.
py::array read_only(py::array a) {
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

py::array signal_view(const Mat& m, py::handle owner) {
  return read_only(
      py::array(py::dtype::of<double>(), {m.cols(), m.rows()}, {kD * m.rows(), kD}, m.data(), owner));
}

py::array matrix_view(const Mat& m, py::handle owner) {
  return read_only(
      py::array(py::dtype::of<double>(), {m.rows(), m.cols()}, {kD, kD * m.rows()}, m.data(), owner));
}

py::array vector_view(const Vec& v, py::handle owner) {
  return read_only(py::array(py::dtype::of<double>(), {v.size()}, {kD}, v.data(), owner));
}

py::array signal_array(Mat m) {
  const py::ssize_t r = m.rows(), c = m.cols();
  return owning(std::move(m), {c, r}, {kD * r, kD});
}

py::array matrix_array(Mat m) {
  const py::ssize_t r = m.rows(), c = m.cols();
  return owning(std::move(m), {r, c}, {kD, kD * r});
}

py::array vector_array(Vec v) {
  const py::ssize_t n = v.size();
  return owning(std::move(v), {n}, {kD});
}

}  // namespace bomhe::python
