// libFuzzer target: the MATLAB v7.3 (HDF5) reader (io/record_mat.cpp, through libhdf5) on any bytes,
// written to a temporary file as the reader takes a name: a valid record or FileError, never a crash,
// an HDF5 error dump, or an allocation the file does not hold. The seeds are MATLAB-style (user
// block, MATLAB_class) and h5py-style (no user block, no class) files.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "io/file_error.hpp"
#include "io/record_mat.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = [] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir && *dir ? dir : "/tmp") + "/bomhe-fuzz-" + std::to_string(::getpid()) + ".mat";
  }();
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  } else {
    return 0;
  }
  for (const char* columns : {"", "u=u,y=y"}) {
    try {
      const bomhe::io::ColumnMap map =
          *columns ? bomhe::io::parse_column_map(columns, "--columns") : bomhe::io::ColumnMap();
      const bomhe::Record r = bomhe::io::read_record_mat(path, map);
      r.validate();
      if (static_cast<double>(r.y.size() + r.u.size()) > 1032.0 * static_cast<double>(size) + 8.0)
        __builtin_trap();
    } catch (const bomhe::io::FileError&) {
    } catch (const bomhe::io::MachineError&) {  // out of memory on a huge but consistent claim
    }
  }
  return 0;
}
