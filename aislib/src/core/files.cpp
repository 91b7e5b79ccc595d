#include "aislib/core/files.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "aislib/core/error.h"

namespace fs = std::filesystem;

namespace aislib::core {
namespace {
std::string temp_name(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid());
}
}  // namespace

void fsync_path(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw IoError("cannot open '" + path + "' to sync it: " + std::strerror(errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && err != EINVAL) throw IoError("cannot sync '" + path + "': " + std::strerror(err));
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
  const std::string tmp = temp_name(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw IoError("cannot write '" + path + "': " + std::strerror(errno));
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw IoError("cannot write '" + path + "': " + std::strerror(err) +
                    " (the previous file is intact)");
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw IoError("cannot write '" + path + "': " + std::strerror(err) +
                  " (the previous file is intact)");
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw IoError("cannot replace '" + path + "': " + std::strerror(err));
  }
  const auto dir = fs::path(path).parent_path();
  fsync_path(dir.empty() ? "." : dir.string());
}

void replace_symlink(const std::string& link, const std::string& target) {
  const std::string tmp = temp_name(link);
  ::unlink(tmp.c_str());
  if (::symlink(target.c_str(), tmp.c_str()) != 0) {
    throw IoError("cannot create link '" + link + "': " + std::strerror(errno));
  }
  if (::rename(tmp.c_str(), link.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw IoError("cannot replace link '" + link + "': " + std::strerror(err));
  }
  const auto dir = fs::path(link).parent_path();
  fsync_path(dir.empty() ? "." : dir.string());
}

}  // namespace aislib::core

#include <malloc.h>

namespace aislib::core {
void tune_allocator() {
  // All three together: one alone made it worse in bench_model.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
}
// About 1,500 page faults per paper-shape training step without it, at about 13 us each on
// these VMs (docs/performance.md).
void use_single_malloc_arena() { mallopt(M_ARENA_MAX, 1); }
}  // namespace aislib::core
