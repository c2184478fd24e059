#pragma once
// Records from MATLAB files: v5/v7 (uncompressed or zlib-compressed data elements, either byte
// order) by the project's own reader on zlib, and v7.3 (HDF5) through libhdf5. Variables are named
// by a column map, as `--columns u=uEst,y=yEst`:
//
//   role=variable[,role=variable...]   role: t, u, y or x; u, y and x may repeat (u=u1,u=u2, in order)
//   role=variable:k  or  role=variable:j-k   columns k, or j..k (1-based, each one channel, in order)
//                                            of a matrix variable held as samples x channels
//
// e.g. `--columns u=data:1,y=data:2-3` reads u from column 1 and two outputs from columns 2 and 3
// of the matrix `data`. Each variable is a real numeric array: a vector (either orientation) is one
// channel, a matrix is (samples x channels), as iddata and most users store signals. y is required
// (unless `outputs` is Outputs::optional: simulate --record); t is optional (0..T when absent);
// without a map the variables named t, u, y and x are used. NaN in y is a missing measurement; u, t
// and x must be finite.
//
// A reader never returns a partial or garbage record: every size a file declares is checked against
// the bytes it holds before anything is allocated (a compressed element against zlib's largest
// ratio, 1032:1), and truncation, corruption, unsupported classes (complex, char, cell, struct,
// sparse) are FileError naming the file and the variable, one line (HDF5's own error stack is
// silenced). v7.3 files written by h5py are read too: class strings of any padding, and datasets
// without a MATLAB_class attribute are taken as NumPy stored them (their dimensions in C order,
// samples first), where MATLAB's own datasets hold the transpose (Fortran order). A malformed map is
// refused by parse_column_map (io/record_csv.hpp) before any file is read.

#include <string>

#include "bomhe/models/types.hpp"
#include "io/record_csv.hpp"

namespace bomhe::io {

// True when this build can read .mat files (v5/v7 always; v7.3 when built with libhdf5).
bool mat_files_supported();
bool mat73_files_supported();

Record read_record_mat(const std::string& path, const ColumnMap& map = {},
                       Outputs outputs = Outputs::required);
// The same from the bytes of a file (`file` names it in messages): v5/v7 only, for the fuzzer.
Record parse_record_mat(const std::string& bytes, const std::string& file, const ColumnMap& map = {},
                        Outputs outputs = Outputs::required);

// The one place a record file is opened by name: *.mat -> read_record_mat, anything else -> CSV
// (read_record_csv with the map). `columns` is the `--columns` text (io/record_csv.hpp's syntax,
// which is the same for both kinds of file, plus the column selection above for .mat).
Record read_record_file(const std::string& path, const std::string& columns = "");
Record read_record_file(const std::string& path, const ColumnMap& map, Outputs outputs = Outputs::required);

}  // namespace bomhe::io
