#include "aislib/core/lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"

namespace aislib::core {
namespace {

std::string read_all(int fd) {
  std::string text;
  char buf[256];
  if (::lseek(fd, 0, SEEK_SET) != 0) return text;
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
    if (text.size() > 4096) break;  // a lock file is one short line
  }
  return text;
}

/// "pid host" from the file; pid 0 when it holds none.
void parse_holder(const std::string& text, long* pid, std::string* host) {
  *pid = 0;
  host->clear();
  size_t i = 0;
  while (i < text.size() && text[i] >= '0' && text[i] <= '9' && *pid < 100000000) {
    *pid = *pid * 10 + (text[i++] - '0');
  }
  while (i < text.size() && text[i] == ' ') ++i;
  while (i < text.size() && text[i] != '\n' && host->size() < 255) host->push_back(text[i++]);
}

/// The file still at `path` is the one `fd` has open (not unlinked by a holder that just left).
bool same_file(int fd, const std::string& path) {
  struct stat a {
  }, b{};
  return ::fstat(fd, &a) == 0 && ::stat(path.c_str(), &b) == 0 && a.st_dev == b.st_dev &&
         a.st_ino == b.st_ino;
}

}  // namespace

RunLock::RunLock(const std::string& dir) : path_(dir + "/lock") {
  int rc = 0;
  for (int attempt = 0;; ++attempt) {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError("cannot create lock file '" + path_ + "': " + std::strerror(errno));
    do {
      rc = ::flock(fd_, LOCK_EX | LOCK_NB);
    } while (rc != 0 && errno == EINTR);
    if (rc != 0 || same_file(fd_, path_) || attempt == 10) break;
    ::close(fd_);  // the previous holder removed the file between our open and flock: retry
  }
  long pid = 0;
  std::string host;
  parse_holder(read_all(fd_), &pid, &host);
  if (rc != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    if (err != EWOULDBLOCK) {
      throw IoError("cannot lock '" + path_ + "': " + std::strerror(err));
    }
    throw Error(ErrorClass::kUsage,
                "run directory '" + dir + "' is in use by process " +
                    (pid > 0 ? std::to_string(pid) : std::string("(unknown pid)")) +
                    (host.empty() ? "" : " on host " + host) + " (lock file " + path_ +
                    "); wait for it to finish or stop it first");
  }
  if (pid > 0 && pid != static_cast<long>(::getpid())) {
    stale_pid_ = pid;
    log_warn("{}: stale lock of process {}{} (no longer running); taking it over", path_, pid,
             host.empty() ? "" : " on " + host);
  }
  char name[256] = {0};
  ::gethostname(name, sizeof(name) - 1);
  const std::string line = std::to_string(::getpid()) + " " + name + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, line.data(), line.size(), 0) < 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw IoError("cannot write lock file '" + path_ + "': " + std::strerror(err));
  }
}

RunLock::~RunLock() {
  if (fd_ < 0) return;
  // Unlink while still holding the lock, so that a waiting process never locks a removed file.
  ::unlink(path_.c_str());
  ::close(fd_);
}

}  // namespace aislib::core
