#pragma once
// Records from MATLAB files (libmatio: v5 and, when libmatio is built with HDF5 as Debian's is,
// v7.3). Variables are named by a column map, as `--columns u=uEst,y=yEst`:
//
//   role=variable[,role=variable...]   role: t, u, y or x; u, y and x may repeat (u=u1,u=u2, in order)
//
// Each variable is a real numeric array: a vector (either orientation) is one channel, a matrix is
// (samples x channels), as iddata and most users store signals. y is required; t is optional (0..T
// when absent); without a map the variables named t, u, y and x are used. NaN in y is a missing
// measurement; u, t and x must be finite. Every problem throws FileError naming the file and the
// variable; a malformed map is refused by parse_column_map (io/record_csv.hpp) before any file is read.

#include <string>

#include "bomhe/models/types.hpp"
#include "io/record_csv.hpp"

namespace bomhe::io {

// True when this build can read .mat files (bomhe_io linked with libmatio).
bool mat_files_supported();

Record read_record_mat(const std::string& path, const ColumnMap& map = {});

// The one place a record file is opened by name: *.mat -> read_record_mat, anything else -> CSV
// (read_record_csv with the map). `columns` is the `--columns` text (io/record_csv.hpp's syntax,
// which is the same for both kinds of file).
Record read_record_file(const std::string& path, const std::string& columns = "");
Record read_record_file(const std::string& path, const ColumnMap& map);

}  // namespace bomhe::io
