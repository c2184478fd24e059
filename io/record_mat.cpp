#include "io/record_mat.hpp"

#include <cmath>
#include <utility>
#include <vector>

#include "io/file_error.hpp"
#include "io/number_format.hpp"
#include "io/record_csv.hpp"
#include "io/run_files.hpp"

#ifdef BOMHE_HAVE_MATIO
#include <matio.h>
#endif

namespace bomhe::io {

#ifdef BOMHE_HAVE_MATIO

bool mat_files_supported() { return true; }

namespace {

struct Role {
  char role;  // 't', 'u', 'y', 'x'
  std::string variable;
};

// The map's variables in role order: t, u.., y.., x.. .
std::vector<Role> roles_of(const ColumnMap& map) {
  std::vector<Role> roles;
  if (!map.t.empty()) roles.push_back(Role{'t', map.t});
  for (const std::string& v : map.u) roles.push_back(Role{'u', v});
  for (const std::string& v : map.y) roles.push_back(Role{'y', v});
  for (const std::string& v : map.x) roles.push_back(Role{'x', v});
  return roles;
}

// A real numeric MATLAB array as a dense column-major matrix.
class MatFile {
 public:
  explicit MatFile(const std::string& path) : path_(path), mat_(Mat_Open(path.c_str(), MAT_ACC_RDONLY)) {
    if (!mat_) throw FileError(path, 0, "", "cannot open as a MATLAB file (v5, v7 or v7.3)");
  }
  ~MatFile() { Mat_Close(mat_); }
  MatFile(const MatFile&) = delete;
  MatFile& operator=(const MatFile&) = delete;

  bool has(const std::string& name) {
    matvar_t* v = Mat_VarReadInfo(mat_, name.c_str());
    if (v) Mat_VarFree(v);
    return v != nullptr;
  }

  Mat read(const std::string& name) {
    matvar_t* v = Mat_VarRead(mat_, name.c_str());
    if (!v) throw FileError(path_, 0, name, "no such variable in the file");
    struct Free {
      matvar_t* v;
      ~Free() { Mat_VarFree(v); }
    } guard{v};
    if (v->isComplex) throw FileError(path_, 0, name, "complex values (expected real numbers)");
    if (v->rank != 2)
      throw FileError(path_, 0, name, "has " + std::to_string(v->rank) + " dimensions (expected 2)");
    const auto rows = static_cast<Eigen::Index>(v->dims[0]), cols = static_cast<Eigen::Index>(v->dims[1]);
    Mat m(rows, cols);
    const Eigen::Index n = rows * cols;
    if (n > 0 && !v->data) throw FileError(path_, 0, name, "no data");
    auto fill = [&](auto* p) {
      for (Eigen::Index i = 0; i < n; ++i) m.data()[i] = static_cast<double>(p[i]);
    };
    switch (v->class_type) {
      case MAT_C_DOUBLE:
        fill(static_cast<const double*>(v->data));
        break;
      case MAT_C_SINGLE:
        fill(static_cast<const float*>(v->data));
        break;
      case MAT_C_INT8:
        fill(static_cast<const mat_int8_t*>(v->data));
        break;
      case MAT_C_UINT8:
        fill(static_cast<const mat_uint8_t*>(v->data));
        break;
      case MAT_C_INT16:
        fill(static_cast<const mat_int16_t*>(v->data));
        break;
      case MAT_C_UINT16:
        fill(static_cast<const mat_uint16_t*>(v->data));
        break;
      case MAT_C_INT32:
        fill(static_cast<const mat_int32_t*>(v->data));
        break;
      case MAT_C_UINT32:
        fill(static_cast<const mat_uint32_t*>(v->data));
        break;
      case MAT_C_INT64:
        fill(static_cast<const mat_int64_t*>(v->data));
        break;
      case MAT_C_UINT64:
        fill(static_cast<const mat_uint64_t*>(v->data));
        break;
      default:
        throw FileError(path_, 0, name, "not a numeric array (struct, cell, char, sparse or object)");
    }
    return m;
  }

 private:
  std::string path_;
  mat_t* mat_;
};

}  // namespace

Record read_record_mat(const std::string& path, const ColumnMap& map) {
  std::vector<Role> roles = roles_of(map);
  MatFile file(path);
  note_input(path);  // the output rule compares every output with it
  if (map.empty()) {
    for (const char* name : {"t", "u", "y", "x"})
      if (file.has(name)) roles.push_back(Role{name[0], name});
    bool has_y = false;
    for (const Role& r : roles) has_y |= r.role == 'y';
    if (!has_y)
      throw FileError(path, 0, "y", "no variable y (name the variables with --columns, e.g. y=yEst)");
  }

  // Samples from the first y: a vector's length, a matrix's rows.
  auto samples_of = [](const Mat& m) { return m.rows() == 1 || m.cols() == 1 ? m.size() : m.rows(); };
  Eigen::Index T = -1;
  std::vector<std::pair<const Role*, Mat>> data;
  for (const Role& r : roles) {
    Mat m = file.read(r.variable);
    if (m.size() == 0) throw FileError(path, 0, r.variable, "empty");
    if (r.role == 'y' && T < 0) T = samples_of(m);
    data.emplace_back(&r, std::move(m));
  }
  Record rec;
  std::vector<Mat> u, y, x;
  for (auto& [r, m] : data) {
    // As channels x samples.
    Mat c;
    if (m.rows() == 1 || m.cols() == 1) {
      if (m.size() != T)
        throw FileError(path, 0, r->variable,
                        "has " + std::to_string(m.size()) + " samples, y has " + std::to_string(T));
      c = Eigen::Map<const Mat>(m.data(), 1, m.size());
    } else {
      if (m.rows() != T)
        throw FileError(path, 0, r->variable,
                        "has " + std::to_string(m.rows()) + " rows (samples), y has " + std::to_string(T) +
                            " samples (matrices are samples x channels)");
      c = m.transpose();
    }
    if (r->role != 'y' && !c.allFinite())
      throw FileError(path, 0, r->variable,
                      "contains a NaN or infinite value (missing values are allowed only in y)");
    if (r->role == 't') {
      if (c.rows() != 1) throw FileError(path, 0, r->variable, "t must be a vector");
      rec.t = c.row(0).transpose();
      for (Eigen::Index k = 1; k < T; ++k)
        if (!(rec.t[k] > rec.t[k - 1]))
          throw FileError(path, 0, r->variable,
                          "not increasing at sample " + std::to_string(k) + ": " + format_number(rec.t[k]) +
                              " after " + format_number(rec.t[k - 1]));
    }
    if (r->role == 'u') u.push_back(std::move(c));
    if (r->role == 'y') y.push_back(std::move(c));
    if (r->role == 'x') x.push_back(std::move(c));
  }
  auto stack = [T](const std::vector<Mat>& parts) {
    Eigen::Index rows = 0;
    for (const Mat& p : parts) rows += p.rows();
    Mat out(rows, T);
    Eigen::Index at = 0;
    for (const Mat& p : parts) {
      out.middleRows(at, p.rows()) = p;
      at += p.rows();
    }
    return out;
  };
  rec.u = stack(u);
  rec.y = stack(y);
  if (!x.empty()) rec.x = stack(x);
  if (rec.t.size() == 0) rec.t = Vec::LinSpaced(T, 0, static_cast<double>(T - 1));
  for (Eigen::Index k = 0; k < rec.y.size(); ++k)
    if (std::isinf(rec.y.data()[k]))
      throw FileError(path, 0, "y", "contains an infinite value (use NaN for a missing measurement)");
  return rec;
}

#else

bool mat_files_supported() { return false; }

Record read_record_mat(const std::string& path, const ColumnMap&) {
  throw FileError(path, 0, "", "this bomhe was built without libmatio, so it cannot read .mat files");
}

#endif

namespace {
bool is_mat_file(const std::string& path) {
  return path.size() >= 4 && path.compare(path.size() - 4, 4, ".mat") == 0;
}
}  // namespace

Record read_record_file(const std::string& path, const std::string& columns) {
  return read_record_file(path, columns.empty() ? ColumnMap() : parse_column_map(columns, "--columns"));
}

Record read_record_file(const std::string& path, const ColumnMap& map) {
  if (is_mat_file(path)) return read_record_mat(path, map);
  return read_record_csv(path, map);
}

}  // namespace bomhe::io
