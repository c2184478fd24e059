#include "io/record_mat.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <new>
#include <utility>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/number_format.hpp"
#include "io/record_csv.hpp"
#include "io/run_files.hpp"

#ifdef BOMHE_HAVE_HDF5
#include <hdf5.h>
#endif

namespace bomhe::io {

namespace {

// deflate's largest compression ratio: a compressed element cannot hold more than this many bytes
// per byte stored (zlib's technical details).
constexpr double kMaxDeflateRatio = 1032.0;

// A MATLAB array as MATLAB sees it: rows x cols, column-major, converted to double.
struct MatArray {
  Eigen::Index rows = 0, cols = 0;
  Mat values;  // rows x cols
};

class MatSource {
 public:
  virtual ~MatSource() = default;
  virtual bool has(const std::string& name) = 0;
  // The variable, or FileError naming the file and the variable.
  virtual MatArray read(const std::string& name) = 0;
};

[[noreturn]] void out_of_memory(const std::string& file, const std::string& name, double bytes) {
  throw MachineError(file + ": variable '" + name + "': out of memory reading " + format_number(bytes) +
                     " bytes");
}

// ---- v5 / v7: the MAT-file format's data elements (tag: type, byte count; 8-byte aligned;
// a "small" element packs both and up to 4 bytes of data into 8 bytes).
enum : std::uint32_t {
  miINT8 = 1,
  miUINT8,
  miINT16,
  miUINT16,
  miINT32,
  miUINT32,
  miSINGLE,
  miDOUBLE = 9,
  miINT64 = 12,
  miUINT64,
  miMATRIX,
  miCOMPRESSED,
  miUTF8,
  miUTF16,
  miUTF32
};
// MATLAB array classes (the array flags' low byte).
enum : std::uint32_t { mxCELL = 1, mxSTRUCT, mxOBJECT, mxCHAR, mxSPARSE, mxDOUBLE, mxUINT64 = 15 };

std::size_t width_of(std::uint32_t type) {
  switch (type) {
    case miINT8:
    case miUINT8:
      return 1;
    case miINT16:
    case miUINT16:
      return 2;
    case miINT32:
    case miUINT32:
    case miSINGLE:
      return 4;
    case miDOUBLE:
    case miINT64:
    case miUINT64:
      return 8;
    default:
      return 0;  // not numeric data
  }
}

class V5File final : public MatSource {
 public:
  V5File(std::string file, std::string bytes) : file_(std::move(file)), data_(std::move(bytes)) {
    if (data_.size() < 128)
      fail("", "truncated or not a MATLAB file: " + std::to_string(data_.size()) +
                   " bytes, shorter than the 128-byte header");
    const char e0 = data_[126], e1 = data_[127];
    std::uint16_t probe = 1;
    unsigned char first = 0;
    std::memcpy(&first, &probe, 1);
    const bool little = first == 1;
    if (e0 == 'I' && e1 == 'M')
      swap_ = !little;  // written little-endian
    else if (e0 == 'M' && e1 == 'I')
      swap_ = little;
    else
      fail("", "not a MATLAB v5, v7 or v7.3 file (no endian indicator in the header)");
    index();
  }

  bool has(const std::string& name) override { return find(name) != nullptr; }

  MatArray read(const std::string& name) override {
    const Entry* e = find(name);
    if (!e) fail(name, "no such variable in the file");
    std::string inflated;
    const unsigned char* p = bytes() + e->offset;
    std::size_t size = e->size;
    if (e->compressed) {
      inflated = inflate_all(*e, name);
      // The inflated text is one miMATRIX element: its tag, then the matrix.
      p = reinterpret_cast<const unsigned char*>(inflated.data()) + 8;
      size = inflated.size() - 8;
    }
    return matrix(p, size, name);
  }

 private:
  struct Entry {
    std::string name;
    std::size_t offset, size;  // of the element's data in the file
    bool compressed;
    std::size_t inflated = 0;  // compressed: the inner element's declared size, tag included
  };
  struct Element {
    std::uint32_t type;
    std::size_t offset, size, next;
  };
  struct Header {
    std::uint32_t cls = 0;
    bool complex = false;
    std::vector<std::int64_t> dims;
    std::string name;
    std::size_t data = 0;  // offset of the first data subelement in the matrix's content
  };

  [[noreturn]] void fail(const std::string& name, const std::string& problem) const {
    throw FileError(file_, 0, name, problem);
  }
  const unsigned char* bytes() const { return reinterpret_cast<const unsigned char*>(data_.data()); }

  std::uint32_t u32(const unsigned char* p) const {
    std::uint32_t v;
    std::memcpy(&v, p, 4);
    return swap_ ? __builtin_bswap32(v) : v;
  }

  // The element whose tag starts at p[pos] inside p[0..end).
  Element element(const unsigned char* p, std::size_t pos, std::size_t end, const std::string& name,
                  const char* what) const {
    if (end < 8 || pos > end - 8) fail(name, std::string("truncated or corrupt: ") + what + " is cut off");
    const std::uint32_t first = u32(p + pos);
    if ((first >> 16) != 0) {  // small element
      const std::size_t size = first >> 16;
      if (size > 4) fail(name, std::string("corrupt: ") + what + " has an invalid tag");
      return Element{first & 0xffffu, pos + 4, size, pos + 8};
    }
    const std::size_t size = u32(p + pos + 4);
    if (size > end - pos - 8)
      fail(name, std::string("truncated or corrupt: ") + what + " claims " + std::to_string(size) +
                     " bytes, " + std::to_string(end - pos - 8) + " remain");
    const std::size_t padded = first == miCOMPRESSED ? size : (size + 7) / 8 * 8;
    return Element{first, pos + 8, size, std::min(end, pos + 8 + padded)};
  }

  // Array flags, dimensions and name of a matrix whose content is p[0..size).
  Header header(const unsigned char* p, std::size_t size, const std::string& known_name) const {
    Header h;
    const Element flags = element(p, 0, size, known_name, "the array flags");
    if (flags.type != miUINT32 || flags.size != 8) fail(known_name, "corrupt: invalid array flags");
    const std::uint32_t f = u32(p + flags.offset);
    h.cls = f & 0xffu;
    h.complex = (f & 0x0800u) != 0;
    const Element dims = element(p, flags.next, size, known_name, "the dimensions");
    if (dims.type != miINT32 || dims.size % 4 != 0 || dims.size < 8 || dims.size > 4 * 64)
      fail(known_name, "corrupt: invalid dimensions");
    for (std::size_t i = 0; i < dims.size / 4; ++i) {
      const auto d = static_cast<std::int32_t>(u32(p + dims.offset + 4 * i));
      if (d < 0) fail(known_name, "corrupt: a negative dimension");
      h.dims.push_back(d);
    }
    const Element name = element(p, dims.next, size, known_name, "the array name");
    if (name.type != miINT8 && name.type != miUTF8) fail(known_name, "corrupt: invalid array name");
    h.name.assign(reinterpret_cast<const char*>(p + name.offset), name.size);
    h.data = name.next;
    return h;
  }

  // Every top-level variable, by name; a cut or inconsistent element fails here, naming the
  // variable when its name can be read.
  void index() {
    const unsigned char* p = bytes();
    const std::size_t end = data_.size();
    for (std::size_t pos = 128; pos < end;) {
      if (end - pos < 8) {
        // Padding after the last element is harmless; anything else is a cut tag.
        bool zeros = true;
        for (std::size_t i = pos; i < end; ++i) zeros = zeros && p[i] == 0;
        if (!zeros) fail("", "truncated or corrupt: a data element's tag is cut off");
        break;
      }
      std::uint32_t first = u32(p + pos);
      const std::uint32_t type = (first >> 16) != 0 ? first & 0xffffu : first;
      if ((type == miMATRIX || type == miCOMPRESSED) && (first >> 16) == 0) {
        const std::size_t declared = u32(p + pos + 4);
        if (declared > end - pos - 8) {
          // Name the variable the cut element holds, when its header survived.
          std::string name;
          try {
            name = type == miMATRIX ? header(p + pos + 8, end - pos - 8, "").name
                                    : inflated_header(p + pos + 8, end - pos - 8, "").name;
          } catch (const FileError&) {
          }
          fail(name, "truncated: its data element claims " + std::to_string(declared) +
                         " bytes, the file holds " + std::to_string(end - pos - 8) + " more");
        }
      }
      const Element e = element(p, pos, end, "", "a data element");
      if (e.type == miMATRIX) {
        const Header h = header(p + e.offset, e.size, "");
        if (!find(h.name)) entries_.push_back(Entry{h.name, e.offset, e.size, false, 0});
      } else if (e.type == miCOMPRESSED) {
        std::size_t inner = 0;
        const Header h = inflated_header(p + e.offset, e.size, "", &inner);
        if (!find(h.name)) entries_.push_back(Entry{h.name, e.offset, e.size, true, inner});
      }
      if (e.next <= pos) fail("", "corrupt: a data element of no size");
      pos = e.next;
    }
  }

  const Entry* find(const std::string& name) const {
    for (const Entry& e : entries_)
      if (e.name == name) return &e;
    return nullptr;
  }

  // The header of a compressed matrix from the first bytes of its inflated stream; `inner` gets
  // the inflated element's declared size (tag included).
  Header inflated_header(const unsigned char* in, std::size_t size, const std::string& name,
                         std::size_t* inner = nullptr) const {
    const std::string head = inflate(in, size, 4096, false, name);
    const auto* p = reinterpret_cast<const unsigned char*>(head.data());
    if (head.size() < 8) fail(name, "corrupt: compressed data too short");
    if (u32(p) != miMATRIX) fail(name, "corrupt: compressed data is not an array");
    const std::size_t declared = u32(p + 4);
    if (static_cast<double>(declared) + 8 > kMaxDeflateRatio * static_cast<double>(size)) {
      std::string n = name;
      try {
        n = header(p + 8, head.size() - 8, name).name;
      } catch (const FileError&) {
      }
      fail(n, "corrupt: declares " + std::to_string(declared) + " bytes, more than its " +
                  std::to_string(size) + " compressed bytes can hold");
    }
    if (inner) *inner = declared + 8;
    // Parse the header from the prefix only (the declared size is checked on the full inflation).
    return header(p + 8, std::min(head.size() - 8, declared), name);
  }

  std::string inflate_all(const Entry& e, const std::string& name) const {
    return inflate(bytes() + e.offset, e.size, e.inflated, true, name);
  }

  // Inflates in[0..size): with `exact`, to exactly `out_size` bytes (the declared size: a stream that
  // ends early or runs on is an error); else at most out_size bytes (a prefix).
  std::string inflate(const unsigned char* in, std::size_t size, std::size_t out_size, bool exact,
                      const std::string& name) const {
    std::string out;
    try {
      out.resize(out_size);
    } catch (const std::bad_alloc&) {
      out_of_memory(file_, name, static_cast<double>(out_size));
    }
    z_stream zs{};
    if (inflateInit(&zs) != Z_OK) throw MachineError(file_ + ": zlib: cannot start inflating");
    struct End {
      z_stream* zs;
      ~End() { inflateEnd(zs); }
    } end_guard{&zs};
    std::size_t in_left = size, out_left = out_size;
    zs.next_in = const_cast<unsigned char*>(in);
    zs.next_out = reinterpret_cast<unsigned char*>(out.data());
    int ret = Z_OK;
    const std::size_t chunk = 1u << 30;
    while (true) {
      if (zs.avail_in == 0 && in_left > 0) {
        zs.avail_in = static_cast<uInt>(std::min(in_left, chunk));
        in_left -= zs.avail_in;
      }
      if (zs.avail_out == 0 && out_left > 0) {
        zs.avail_out = static_cast<uInt>(std::min(out_left, chunk));
        out_left -= zs.avail_out;
      }
      if (zs.avail_out == 0) break;  // the output is full
      ret = ::inflate(&zs, Z_NO_FLUSH);
      if (ret == Z_STREAM_END) break;
      if (ret == Z_BUF_ERROR && zs.avail_in == 0 && in_left == 0) break;  // input exhausted
      if (ret != Z_OK)
        fail(name, "corrupt: compressed data damaged (zlib: " + std::string(zs.msg ? zs.msg : "error") + ")");
    }
    const std::size_t produced = out_size - out_left - zs.avail_out;
    if (!exact) {
      out.resize(produced);
      return out;
    }
    if (produced < out_size)
      fail(name, "truncated or corrupt: compressed data ends after " + std::to_string(produced) + " of " +
                     std::to_string(out_size) + " bytes");
    if (ret != Z_STREAM_END) {
      // Full: the stream must end here, not hold more than declared.
      unsigned char extra;
      zs.next_out = &extra;
      zs.avail_out = 1;
      if (zs.avail_in == 0 && in_left > 0) zs.avail_in = static_cast<uInt>(std::min(in_left, chunk));
      const int r = ::inflate(&zs, Z_NO_FLUSH);
      if (r != Z_STREAM_END || zs.avail_out == 0)
        fail(name, "corrupt: compressed data does not end where its size says");
    }
    return out;
  }

  MatArray matrix(const unsigned char* p, std::size_t size, const std::string& name) const {
    const Header h = header(p, size, name);
    if (h.cls == mxSPARSE || h.cls < mxDOUBLE || h.cls > mxUINT64)
      fail(name, "not a numeric array (struct, cell, char, sparse or object)");
    if (h.complex) fail(name, "complex values (expected real numbers)");
    if (h.dims.size() != 2) fail(name, "has " + std::to_string(h.dims.size()) + " dimensions (expected 2)");
    MatArray a;
    a.rows = static_cast<Eigen::Index>(h.dims[0]);
    a.cols = static_cast<Eigen::Index>(h.dims[1]);
    const double numel = static_cast<double>(h.dims[0]) * static_cast<double>(h.dims[1]);
    if (numel == 0) {
      a.values.resize(a.rows, a.cols);
      return a;
    }
    const Element re = element(p, h.data, size, name, "the array's data");
    const std::size_t w = width_of(re.type);
    if (w == 0) fail(name, "corrupt: the array's data is not numbers");
    if (static_cast<double>(re.size) != numel * static_cast<double>(w))
      fail(name, "truncated or corrupt: " + std::to_string(h.dims[0]) + "x" + std::to_string(h.dims[1]) +
                     " values declared, " + std::to_string(re.size / w) + " stored");
    try {
      a.values.resize(a.rows, a.cols);
    } catch (const std::bad_alloc&) {
      out_of_memory(file_, name, numel * 8);
    }
    convert(p + re.offset, re.type, static_cast<std::size_t>(numel), a.values.data());
    return a;
  }

  void convert(const unsigned char* p, std::uint32_t type, std::size_t n, double* out) const {
    auto run = [&](auto tag) {
      using T = decltype(tag);
      for (std::size_t i = 0; i < n; ++i) {
        unsigned char b[sizeof(T)];
        std::memcpy(b, p + i * sizeof(T), sizeof(T));
        if (swap_)
          for (std::size_t k = 0; k < sizeof(T) / 2; ++k) std::swap(b[k], b[sizeof(T) - 1 - k]);
        T v;
        std::memcpy(&v, b, sizeof(T));
        out[i] = static_cast<double>(v);
      }
    };
    switch (type) {
      case miINT8:
        run(std::int8_t{});
        break;
      case miUINT8:
        run(std::uint8_t{});
        break;
      case miINT16:
        run(std::int16_t{});
        break;
      case miUINT16:
        run(std::uint16_t{});
        break;
      case miINT32:
        run(std::int32_t{});
        break;
      case miUINT32:
        run(std::uint32_t{});
        break;
      case miSINGLE:
        run(float{});
        break;
      case miDOUBLE:
        run(double{});
        break;
      case miINT64:
        run(std::int64_t{});
        break;
      case miUINT64:
        run(std::uint64_t{});
        break;
      default:
        break;
    }
  }

  std::string file_;
  std::string data_;
  bool swap_ = false;
  std::vector<Entry> entries_;
};

// ---- v7.3: HDF5, read with libhdf5 (one call at a time: the library's global state is guarded).
#ifdef BOMHE_HAVE_HDF5

std::mutex& hdf5_mutex() {
  static std::mutex m;
  return m;
}

// HDF5 prints its error stack on stderr unless told not to; the reader's own message says it all.
void silence_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

class H5Handle {
 public:
  H5Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Handle() {
    if (id_ >= 0) close_(id_);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

class H5File final : public MatSource {
 public:
  H5File(std::string file, double file_size) : file_(std::move(file)), file_size_(file_size) {
    std::lock_guard<std::mutex> lock(hdf5_mutex());
    silence_hdf5();
    id_ = H5Fopen(file_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id_ < 0)
      throw FileError(file_, 0, "", "truncated or corrupt MATLAB v7.3 (HDF5) file: cannot open it");
  }
  ~H5File() override {
    std::lock_guard<std::mutex> lock(hdf5_mutex());
    H5Fclose(id_);
  }

  bool has(const std::string& name) override {
    if (!valid_name(name)) return false;
    std::lock_guard<std::mutex> lock(hdf5_mutex());
    silence_hdf5();
    return H5Lexists(id_, name.c_str(), H5P_DEFAULT) > 0;
  }

  MatArray read(const std::string& name) override {
    if (!valid_name(name)) fail(name, "no such variable in the file");
    std::lock_guard<std::mutex> lock(hdf5_mutex());
    silence_hdf5();
    if (H5Lexists(id_, name.c_str(), H5P_DEFAULT) <= 0) fail(name, "no such variable in the file");
    H5Handle ds(H5Dopen2(id_, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) {
      H5Handle group(H5Gopen2(id_, name.c_str(), H5P_DEFAULT), H5Gclose);
      if (group.ok()) fail(name, "not a numeric array (struct, cell, char, sparse or object)");
      fail(name, "truncated or corrupt: cannot open the variable");
    }
    const std::string cls = class_attribute(ds.get(), name);
    if (!cls.empty() && cls != "double" && cls != "single" && cls != "logical" && cls != "int8" &&
        cls != "uint8" && cls != "int16" && cls != "uint16" && cls != "int32" && cls != "uint32" &&
        cls != "int64" && cls != "uint64")
      fail(name, "not a numeric array (MATLAB class " + printable(cls) + ")");
    if (H5Aexists(ds.get(), "MATLAB_sparse") > 0) fail(name, "not a numeric array (sparse)");
    if (H5Aexists(ds.get(), "MATLAB_empty") > 0) return MatArray{0, 0, Mat()};
    H5Handle type(H5Dget_type(ds.get()), H5Tclose);
    if (!type.ok()) fail(name, "truncated or corrupt: cannot read the variable's type");
    const H5T_class_t tc = H5Tget_class(type.get());
    if (tc == H5T_COMPOUND) fail(name, "complex values (expected real numbers)");
    if (tc != H5T_INTEGER && tc != H5T_FLOAT)
      fail(name, "not a numeric array (struct, cell, char, sparse or object)");
    H5Handle space(H5Dget_space(ds.get()), H5Sclose);
    const int rank = space.ok() ? H5Sget_simple_extent_ndims(space.get()) : -1;
    if (rank < 0) fail(name, "truncated or corrupt: cannot read the variable's dimensions");
    if (rank > 2) fail(name, "has " + std::to_string(rank) + " dimensions (expected 2)");
    hsize_t dims[2] = {1, 1};
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0)
      fail(name, "truncated or corrupt: cannot read the variable's dimensions");
    if (rank == 1) dims[1] = 1;
    const double numel = static_cast<double>(dims[0]) * static_cast<double>(dims[1]);
    const double declared = numel * static_cast<double>(H5Tget_size(type.get()));
    check_storage(ds.get(), name, declared);
    std::vector<double> buffer;
    try {
      buffer.resize(static_cast<std::size_t>(numel));
    } catch (const std::bad_alloc&) {
      out_of_memory(file_, name, numel * 8);
    } catch (const std::length_error&) {
      out_of_memory(file_, name, numel * 8);
    }
    if (numel > 0 && H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data()) < 0)
      fail(name, "truncated or corrupt: cannot read the variable's data");
    MatArray a;
    // HDF5 stores row-major dims (d0, d1). MATLAB wrote its (rows x cols) column-major array as
    // (cols, rows): the buffer is already MATLAB's. A dataset without a MATLAB class (h5py, NumPy)
    // means (d0 x d1) as NumPy shows it: transpose into column-major.
    const bool matlab = !cls.empty();
    const Eigen::Index d0 = static_cast<Eigen::Index>(dims[0]), d1 = static_cast<Eigen::Index>(dims[1]);
    if (rank == 1) {
      a.rows = d0;
      a.cols = 1;
      a.values = Eigen::Map<const Mat>(buffer.data(), d0, 1);
    } else if (matlab) {
      a.rows = d1;
      a.cols = d0;
      a.values = Eigen::Map<const Mat>(buffer.data(), d1, d0);
    } else {
      a.rows = d0;
      a.cols = d1;
      a.values = Eigen::Map<const Mat>(buffer.data(), d1, d0).transpose();
    }
    return a;
  }

 private:
  [[noreturn]] void fail(const std::string& name, const std::string& problem) const {
    throw FileError(file_, 0, name, problem);
  }
  static bool valid_name(const std::string& name) {
    return !name.empty() && name.find('/') == std::string::npos && name != "." && name != "..";
  }

  // MATLAB_class as text ("" when absent): fixed or variable length, NUL- or space-padded or
  // terminated, as MATLAB, h5py and hdf5storage write it.
  std::string class_attribute(hid_t ds, const std::string& name) const {
    if (H5Aexists(ds, "MATLAB_class") <= 0) return "";
    H5Handle attr(H5Aopen(ds, "MATLAB_class", H5P_DEFAULT), H5Aclose);
    H5Handle type(attr.ok() ? H5Aget_type(attr.get()) : -1, H5Tclose);
    if (!type.ok() || H5Tget_class(type.get()) != H5T_STRING)
      fail(name, "corrupt: invalid MATLAB_class attribute");
    std::string text;
    if (H5Tis_variable_str(type.get()) > 0) {
      H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mem.get(), H5T_VARIABLE);
      char* s = nullptr;
      if (H5Aread(attr.get(), mem.get(), &s) < 0) fail(name, "corrupt: unreadable MATLAB_class attribute");
      if (s) text = s;
      H5free_memory(s);
    } else {
      const std::size_t size = H5Tget_size(type.get());
      if (size == 0 || size > 256) fail(name, "corrupt: invalid MATLAB_class attribute");
      H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mem.get(), size);
      H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);
      std::vector<char> buf(size + 1, '\0');
      if (H5Aread(attr.get(), mem.get(), buf.data()) < 0)
        fail(name, "corrupt: unreadable MATLAB_class attribute");
      text.assign(buf.data(), std::strlen(buf.data()));
    }
    while (!text.empty() && (text.back() == ' ' || text.back() == '\0')) text.pop_back();
    return text;
  }

  // A file cannot claim more data than it holds: contiguous data must lie inside the file,
  // compressed chunks hold at most kMaxDeflateRatio times their size.
  void check_storage(hid_t ds, const std::string& name, double declared) const {
    if (declared == 0) return;
    const double stored = static_cast<double>(H5Dget_storage_size(ds));
    H5Handle dcpl(H5Dget_create_plist(ds), H5Pclose);
    const H5D_layout_t layout = dcpl.ok() ? H5Pget_layout(dcpl.get()) : H5D_LAYOUT_ERROR;
    const std::string claim = "declares " + format_number(declared) + " bytes of data, ";
    if (layout == H5D_CONTIGUOUS) {
      const haddr_t at = H5Dget_offset(ds);
      if (stored < declared || at == HADDR_UNDEF)
        fail(name, "truncated or corrupt: " + claim + "the file stores " + format_number(stored));
      // H5Dget_offset is the data's address in the file (the user block, MATLAB's 512-byte header,
      // included).
      if (static_cast<double>(at) + declared > file_size_)
        fail(name, "truncated: " + claim + "the file ends " +
                       format_number(static_cast<double>(at) + declared - file_size_) + " bytes before them");
    } else if (layout == H5D_CHUNKED) {
      if (stored == 0 || declared > kMaxDeflateRatio * stored || stored > file_size_)
        fail(name, "truncated or corrupt: " + claim + "the file stores " + format_number(stored));
    } else if (layout == H5D_COMPACT) {
      if (stored < declared) fail(name, "corrupt: " + claim + "the file stores " + format_number(stored));
    } else {
      fail(name, "corrupt: unknown storage layout");
    }
  }

  std::string file_;
  double file_size_;
  hid_t id_ = -1;
};

#endif

bool is_hdf5(const std::string& bytes_head) {
  // HDF5's signature sits at 0 or after a user block of 512, 1024, 2048, ... bytes (MATLAB: 512).
  static const char sig[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  for (std::size_t at = 0; at + 8 <= bytes_head.size(); at = at == 0 ? 512 : 2 * at)
    if (std::memcmp(bytes_head.data() + at, sig, 8) == 0) return true;
  return false;
}

struct Role {
  char role;             // 't', 'u', 'y', 'x'
  std::string variable;  // as named in the map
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

// "name:k" or "name:j-k" -> name and 1-based columns j..k; false when `spec` is not that form.
bool column_selection(const std::string& spec, std::string& name, long& first, long& last) {
  const auto colon = spec.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == spec.size()) return false;
  const std::string sel = spec.substr(colon + 1);
  const auto dash = sel.find('-');
  auto number = [](const std::string& s, long& v) {
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos) return false;
    v = std::stol(s);
    return v >= 1;
  };
  if (dash == std::string::npos) {
    if (!number(sel, first)) return false;
    last = first;
  } else if (!number(sel.substr(0, dash), first) || !number(sel.substr(dash + 1), last) || last < first) {
    return false;
  }
  name = spec.substr(0, colon);
  return true;
}

Record assemble(MatSource& file, const std::string& path, const ColumnMap& map, Outputs outputs) {
  std::vector<Role> roles = roles_of(map);
  if (map.empty()) {
    for (const char* name : {"t", "u", "y", "x"})
      if (file.has(name)) roles.push_back(Role{name[0], name});
    bool has_y = false;
    for (const Role& r : roles) has_y |= r.role == 'y';
    if (!has_y && outputs == Outputs::required)
      throw FileError(path, 0, "y", "no variable y (name the variables with --columns, e.g. y=yEst)");
  }
  // Each role as channels x samples; the samples come from the first y (a vector's length, a
  // matrix's rows), else the first variable.
  struct Read {
    const Role* role;
    Mat channels;  // channels x samples
  };
  std::vector<Read> data;
  Eigen::Index T = -1;
  const Role* first = nullptr;
  for (const Role& r : roles)
    if (!first || (r.role == 'y' && first->role != 'y')) first = &r;
  for (const Role& r : roles) {
    std::string name = r.variable;
    long c0 = 0, c1 = 0;
    const bool selected = !file.has(name) && column_selection(r.variable, name, c0, c1);
    const MatArray a = file.read(name);
    if (a.values.size() == 0) throw FileError(path, 0, r.variable, "empty");
    const bool vector = a.rows == 1 || a.cols == 1;
    const Eigen::Index samples = vector ? a.values.size() : a.rows;
    if (&r == first) T = samples;
    Mat c;
    if (selected) {
      const Eigen::Index width = vector ? 1 : a.cols;
      if (c1 > width)
        throw FileError(path, 0, r.variable,
                        "selects column " + std::to_string(c1) + ", but " + name + " has " +
                            std::to_string(width) + (width == 1 ? " column" : " columns") +
                            " (as samples x channels)");
      c = vector ? Mat(Eigen::Map<const Mat>(a.values.data(), 1, a.values.size()))
                 : Mat(a.values.middleCols(c0 - 1, c1 - c0 + 1).transpose());
    } else {
      c = vector ? Mat(Eigen::Map<const Mat>(a.values.data(), 1, a.values.size()))
                 : Mat(a.values.transpose());
    }
    data.push_back(Read{&r, std::move(c)});
  }
  if (T < 0) throw FileError(path, 0, "", "no variable to read (name them with --columns, e.g. u=uIn)");
  Record rec;
  std::vector<Mat> u, y, x;
  for (Read& d : data) {
    const Role* r = d.role;
    if (d.channels.cols() != T)
      throw FileError(path, 0, r->variable,
                      "has " + std::to_string(d.channels.cols()) +
                          (d.channels.rows() > 1 ? " rows (samples), " : " samples, ") +
                          (first->role == 'y' ? std::string("y") : first->variable) + " has " +
                          std::to_string(T) +
                          (d.channels.rows() > 1 ? " samples (matrices are samples x channels)" : ""));
    if (r->role != 'y' && !d.channels.allFinite())
      throw FileError(path, 0, r->variable,
                      "contains a NaN or infinite value (missing values are allowed only in y)");
    if (r->role == 't') {
      if (d.channels.rows() != 1) throw FileError(path, 0, r->variable, "t must be a vector");
      rec.t = d.channels.row(0).transpose();
      for (Eigen::Index k = 1; k < T; ++k)
        if (!(rec.t[k] > rec.t[k - 1]))
          throw FileError(path, 0, r->variable,
                          "not increasing at sample " + std::to_string(k) + ": " + format_number(rec.t[k]) +
                              " after " + format_number(rec.t[k - 1]));
    }
    if (r->role == 'u') u.push_back(std::move(d.channels));
    if (r->role == 'y') y.push_back(std::move(d.channels));
    if (r->role == 'x') x.push_back(std::move(d.channels));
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

}  // namespace

bool mat_files_supported() { return true; }

bool mat73_files_supported() {
#ifdef BOMHE_HAVE_HDF5
  return true;
#else
  return false;
#endif
}

Record parse_record_mat(const std::string& bytes, const std::string& file, const ColumnMap& map,
                        Outputs outputs) {
  if (is_hdf5(bytes)) throw FileError(file, 0, "", "a MATLAB v7.3 (HDF5) file: read it by name");
  V5File v5(file, bytes);
  return assemble(v5, file, map, outputs);
}

Record read_record_mat(const std::string& path, const ColumnMap& map, Outputs outputs) {
  // A v7.3 file is read by libhdf5, by name: only its head is read here (and the file registered
  // as an input); a v5 file is read whole, completely or not at all.
  std::string head(2048 + 8, '\0');
  double size = 0;
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw FileError(path, 0, "", std::string("cannot open: ") + std::strerror(errno));
    struct stat st;
    const bool ok = ::fstat(fd, &st) == 0;
    if (ok && S_ISDIR(st.st_mode)) {
      ::close(fd);
      throw FileError(path, 0, "", "cannot open: is a directory");
    }
    note_input_fd(fd, path);
    const ssize_t n = ::pread(fd, head.data(), head.size(), 0);
    ::close(fd);
    head.resize(n > 0 ? static_cast<std::size_t>(n) : 0);
    size = ok ? static_cast<double>(st.st_size) : 0;
  }
  if (is_hdf5(head)) {
#ifdef BOMHE_HAVE_HDF5
    H5File h5(path, size);
    return assemble(h5, path, map, outputs);
#else
    (void)size;
    throw FileError(path, 0, "", "a MATLAB v7.3 (HDF5) file, and this bomhe was built without libhdf5");
#endif
  }
  V5File v5(path, read_text_file(path));
  return assemble(v5, path, map, outputs);
}

namespace {
bool is_mat_file(const std::string& path) {
  return path.size() >= 4 && path.compare(path.size() - 4, 4, ".mat") == 0;
}
}  // namespace

Record read_record_file(const std::string& path, const std::string& columns) {
  return read_record_file(path, columns.empty() ? ColumnMap() : parse_column_map(columns, "--columns"));
}

Record read_record_file(const std::string& path, const ColumnMap& map, Outputs outputs) {
  if (is_mat_file(path)) return read_record_mat(path, map, outputs);
  return read_record_csv(path, map, outputs);
}

}  // namespace bomhe::io
