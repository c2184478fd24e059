#include "files.hpp"

#include <pybind11/stl.h>

#include "io/arguments.hpp"

namespace bomhe::python {

namespace {
const char* kSources = "_bomhe_sources";

std::string type_name(const py::handle& obj) { return py::str(py::type::of(obj).attr("__name__")); }
}  // namespace

std::optional<std::string> path_argument(const py::handle& obj) {
  if (py::isinstance<py::str>(obj)) return obj.cast<std::string>();
  if (py::hasattr(obj, "__fspath__")) {
    const py::object p = py::module_::import("os").attr("fspath")(obj);
    if (py::isinstance<py::str>(p)) return p.cast<std::string>();
  }
  return std::nullopt;
}

std::string output_path_argument(const py::handle& obj) {
  const std::optional<std::string> p = path_argument(obj);
  if (!p || p->empty())
    throw InvalidInput("path: expected a file name (str or os.PathLike), got " + type_name(obj));
  return *p;
}

const Record& record_argument(const py::handle& obj) {
  try {
    return obj.cast<const Record&>();
  } catch (const py::cast_error&) {
    throw InvalidInput("record: expected a bomhe.Record, got " + type_name(obj));
  }
}

std::vector<io::InputFile> sources_of(const py::handle& record) {
  std::vector<io::InputFile> out;
  if (!py::hasattr(record, kSources)) return out;
  for (const py::handle item : record.attr(kSources)) {
    const auto t = item.cast<py::tuple>();
    out.push_back(io::InputFile{static_cast<dev_t>(t[0].cast<unsigned long long>()),
                                static_cast<ino_t>(t[1].cast<unsigned long long>()),
                                t[2].cast<std::string>()});
  }
  return out;
}

void set_sources(const py::handle& record, const std::vector<io::InputFile>& files) {
  py::list l;
  for (const io::InputFile& f : files)
    l.append(py::make_tuple(static_cast<unsigned long long>(f.dev), static_cast<unsigned long long>(f.ino),
                            f.path));
  record.attr(kSources) = py::tuple(l);
}

long long int_argument(const py::handle& obj, const char* name, long long lo, long long hi) {
  if (py::isinstance<py::bool_>(obj) || !py::hasattr(obj, "__index__"))
    throw InvalidInput(std::string(name) + ": expected an integer, got " + type_name(obj));
  const py::int_ v = py::reinterpret_steal<py::int_>(PyNumber_Index(obj.ptr()));
  if (!v) throw py::error_already_set();
  int overflow = 0;
  const long long x = PyLong_AsLongLongAndOverflow(v.ptr(), &overflow);
  if (overflow != 0)
    throw InvalidInput(std::string(name) + ": " + std::string(py::str(static_cast<py::handle>(v))) +
                       " not in range " + std::to_string(lo) + " to " + std::to_string(hi));
  return io::require_in_range(x, lo, hi, name);
}

std::optional<std::uint64_t> seed_argument(const py::handle& obj) {
  if (obj.is_none()) return std::nullopt;
  if (py::isinstance<py::bool_>(obj) || !py::hasattr(obj, "__index__"))
    throw InvalidInput("seed: expected an integer in 0..18446744073709551615, got " + type_name(obj));
  const py::object v = py::reinterpret_steal<py::object>(PyNumber_Index(obj.ptr()));
  if (!v) throw py::error_already_set();
  return io::parse_seed(std::string(py::str(v)), "seed");  // the CLI's rule: the decimal text
}

}  // namespace bomhe::python
