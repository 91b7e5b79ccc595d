#pragma once
// An exclusive lock on a run directory, so that two processes never train into the same one.
// Torch-free.

#include <string>

namespace aislib::core {

/// Holds `<dir>/lock` for its lifetime: an flock(2) on the file, which also holds the holder's
/// pid and host. The kernel drops an flock when its process dies, so a lock file left behind by a
/// crashed or killed process is stale: it is detected (the lock is free although the file names a
/// pid), logged with that pid and taken over.
class RunLock {
 public:
  /// Takes the lock or throws core::Error(kUsage) "run directory 'D' is in use by process P on
  /// host H (lock file D/lock)"; core::IoError when the file cannot be created.
  explicit RunLock(const std::string& dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

  const std::string& path() const { return path_; }
  /// The pid a stale lock file named when this lock took it over; 0 if there was none.
  long stale_pid() const { return stale_pid_; }

 private:
  std::string path_;
  int fd_ = -1;
  long stale_pid_ = 0;
};

}  // namespace aislib::core
