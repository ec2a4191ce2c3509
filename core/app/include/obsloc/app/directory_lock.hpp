// The advisory lock of an output directory (a campaign's, a sweep's): while one obsloc run
// holds it, a second run into the same directory stops at once instead of interleaving writes.
#pragma once

#include <string>

namespace obsloc {

// flock(2) on DIR/FILE, which holds the holder's PID. Taken before anything is written into
// DIR and held for the object's lifetime; the kernel drops it with the process (an exit, a
// crash, SIGKILL), so a rerun after any of them finds it free. The file itself stays (removing
// it would let a third run lock a new file while a second still holds the old one).
// Throws std::runtime_error when another process holds it (naming its PID) or on I/O failure.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::string& dir, const std::string& file = "campaign.lock");
  ~DirectoryLock();  // unlocks
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace obsloc
