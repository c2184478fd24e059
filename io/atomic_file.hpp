#pragma once
// Output files are replaced atomically (SPEC §7): the content goes to a temporary file in the same
// directory, is flushed to disk (fsync) and renamed over the target. On any error the existing
// target is untouched, the temporary file is removed and a FileError is thrown. Targets that are
// not regular files (a device, a FIFO, "-" for stdout) are written straight, never replaced; a
// symlink to a file replaces the file it points to. Subcommands use io/run_files.hpp on top.
// Temporaries alive when SIGINT, SIGTERM or SIGHUP arrives are removed before the process dies
// (handlers installed on the first temporary, only where the signal had its default action).

#include <functional>
#include <ostream>
#include <string>

namespace bomhe::io {

void write_file_atomically(const std::string& path, const std::string& content);
// `produce` writes the content; if it throws, nothing is replaced and the exception propagates.
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& produce);

// A temporary path next to `path` (same directory, so the final rename cannot cross file systems),
// created empty and exclusively. For writers that are not streams (gnuplot's `set output`).
std::string make_temporary_beside(const std::string& path);
// fsync + rename `temporary` over `path`; removes `temporary` and throws FileError on failure.
void commit_temporary(const std::string& temporary, const std::string& path);

// Fails (FileError) unless a file can be created beside `path`: checked before a long computation
// so that its result is not lost to an unwritable output directory.
void check_writable(const std::string& path);

// Whole file as text, read completely (the byte count is checked against the file's size) or not
// at all: FileError "cannot open: <reason>" (bad input, exit 2) when it cannot be opened,
// MachineError (exit 1) when reading fails (I/O error, out of memory, the file changed). The file
// is registered as an input of the run (io/run_files.hpp).
std::string read_text_file(const std::string& path);

}  // namespace bomhe::io
