#pragma once
// Error types shared by every area. Torch-free.

#include <stdexcept>
#include <string>

namespace aislib::core {

/// Error classes; the CLI maps each to a distinct exit code (see docs/cli.md).
enum class ErrorClass : int {
  kGeneric = 1,
  kUsage = 2,
  kParse = 3,       ///< malformed input file (BVH, curves, YAML)
  kConfig = 4,      ///< invalid configuration values
  kData = 5,        ///< well-formed data that cannot be used (NaN, too short, mismatch)
  kCheckpoint = 6,  ///< unreadable or inconsistent checkpoint
  kIo = 7,          ///< file system failure
};

class Error : public std::runtime_error {
 public:
  Error(ErrorClass error_class, const std::string& message)
      : std::runtime_error(message), error_class_(error_class) {}
  ErrorClass error_class() const { return error_class_; }

 private:
  ErrorClass error_class_;
};

/// A malformed file: the message names the file, the 1-based line and what was expected.
class ParseError : public Error {
 public:
  ParseError(const std::string& file, int line, const std::string& what)
      : Error(ErrorClass::kParse, file + ":" + std::to_string(line) + ": " + what),
        file_(file),
        line_(line) {}
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

class DataError : public Error {
 public:
  explicit DataError(const std::string& message) : Error(ErrorClass::kData, message) {}
};

class IoError : public Error {
 public:
  explicit IoError(const std::string& message) : Error(ErrorClass::kIo, message) {}
};

/// Reads a whole file; throws IoError naming the path on failure.
std::string read_text_file(const std::string& path);

}  // namespace aislib::core
