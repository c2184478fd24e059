#pragma once
// The error type of the bomhe command's file formats: an InvalidInput that knows where it happened.

#include <stdexcept>
#include <string>

#include "bomhe/models/types.hpp"

namespace bomhe::io {

// `s` with control bytes, malformed UTF-8 and the invisible BOM written as \xNN, so that a message
// is never cut at a NUL nor hides a byte. Every FileError message goes through it.
std::string printable(const std::string& s);

// what() reads  "<file>[:<line>]: [field '<field>': ]<problem>",  e.g.
//   record.csv:17: field 'u1': not a number: "abc"
// line 0 means the whole file (or a position JSON cannot give); an empty field means the line itself.
class FileError : public InvalidInput {
 public:
  FileError(std::string file, int line, std::string field, std::string problem);

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  int line_;
  std::string field_;
  std::string problem_;
};

// A failure of the machine rather than of the input (out of memory, an I/O error while reading):
// exit status 1. what() names the file.
class MachineError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace bomhe::io
