#pragma once
// The primitives under the output rule (io/run_files.hpp, which every writer uses): temporaries
// beside a target, their durable rename, and reading an input completely. Temporaries alive when
// SIGINT, SIGTERM or SIGHUP arrives are removed before the process dies (handlers installed on the
// first temporary, only where the signal had its default action).

#include <functional>
#include <ostream>
#include <string>

namespace bomhe::io {

// write_output (io/run_files.hpp) under its older name: the output rule, applied to `path`.
void write_file_atomically(const std::string& path, const std::string& content);
// `produce` writes the content; if it throws, nothing is replaced and the exception propagates.
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& produce);

// A temporary path next to `path` (same directory, so the final rename cannot cross file systems),
// created empty and exclusively: `.<name>.tmp.XXXXXX`, the name shortened when that would exceed
// the directory's name limit. FileError when it cannot be created.
std::string make_temporary_beside(const std::string& path);
// fsync + rename `temporary` over `path` (keeping the permissions of the file replaced); removes
// `temporary` and throws MachineError on failure.
void commit_temporary(const std::string& temporary, const std::string& path);
// Removes a temporary made by make_temporary_beside.
void remove_temporary(const std::string& temporary);

// Fails (FileError) unless a file can be created beside `path`: checked before a long computation
// so that its result is not lost to an unwritable output directory.
void check_writable(const std::string& path);

// Whole file as text, read completely (the byte count is checked against the file's size) or not
// at all: FileError "cannot open: <reason>" (bad input, exit 2) when it cannot be opened,
// MachineError (exit 1) when reading fails (I/O error, out of memory, the file changed). The file
// is registered as an input of the run (io/run_files.hpp).
std::string read_text_file(const std::string& path);

}  // namespace bomhe::io
