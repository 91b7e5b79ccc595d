#pragma once
// SHA-256 (FIPS 180-4), for the model zoo's integrity check (docs/models.md, "Model zoo").
// Torch-free.

#include <cstddef>
#include <cstdint>
#include <string>

namespace aislib::core {

/// Incremental SHA-256: update() any number of times, then hex() once.
class Sha256 {
 public:
  Sha256();
  void update(const void* data, size_t size);
  /// The digest as 64 lowercase hex digits; the object is spent afterwards.
  std::string hex();

 private:
  void block(const unsigned char* p);
  uint32_t h_[8];
  unsigned char buffer_[64];
  size_t buffered_ = 0;
  uint64_t total_ = 0;
};

/// SHA-256 of a byte string, as 64 lowercase hex digits.
std::string sha256_hex(const std::string& bytes);
/// SHA-256 of a file's bytes; throws IoError naming the path when it cannot be read.
std::string sha256_file(const std::string& path);

}  // namespace aislib::core
