// libFuzzer target: the MATLAB v5/v7 reader (io/record_mat.cpp) on any bytes must return a valid
// record or throw FileError — never crash, read out of bounds, allocate what the bytes do not hold,
// or hand back a record the library refuses. Both the named map and the default names are tried.
#include <cstddef>
#include <cstdint>
#include <string>

#include "io/file_error.hpp"
#include "io/record_mat.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  for (const char* columns : {"", "u=u,y=y", "u=data:1,y=data:2-3"}) {
    try {
      const bomhe::io::ColumnMap map =
          *columns ? bomhe::io::parse_column_map(columns, "--columns") : bomhe::io::ColumnMap();
      const bomhe::Record r = bomhe::io::parse_record_mat(bytes, "fuzz.mat", map);
      r.validate();
      // The record holds no more values than the bytes (8 per double at most, from 1-byte
      // integers, or 1032 x for zlib-compressed data).
      if (static_cast<double>(r.y.size() + r.u.size()) > 1032.0 * static_cast<double>(size) + 8.0)
        __builtin_trap();
    } catch (const bomhe::io::FileError&) {
    }
  }
  return 0;
}
