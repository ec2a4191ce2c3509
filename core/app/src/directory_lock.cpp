// The directory lock: open, flock without waiting, the holder's PID written or read.
#include "obsloc/app/directory_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include <fmt/format.h>

namespace obsloc {
namespace fs = std::filesystem;

DirectoryLock::DirectoryLock(const std::string& dir, const std::string& file) {
  const fs::path path = fs::path(dir) / file;
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw std::runtime_error(fmt::format("{}: cannot open the lock file: {}", path.string(),
                                         std::strerror(errno)));
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    if (err != EWOULDBLOCK) {
      ::close(fd_);
      throw std::runtime_error(fmt::format("{}: cannot lock: {}", path.string(), std::strerror(err)));
    }
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    std::string pid(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
    pid.erase(pid.find_last_not_of(" \n") + 1);
    throw std::runtime_error(fmt::format(
        "{}: another obsloc run ({}) is writing into this directory (it holds {}); wait for "
        "it to end or use another --out",
        dir, pid.empty() ? "PID not written yet" : "PID " + pid, path.string()));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 ||
      ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int err = errno;
    ::close(fd_);
    throw std::runtime_error(fmt::format("{}: writing the lock file failed: {}", path.string(),
                                         std::strerror(err)));
  }
}

DirectoryLock::~DirectoryLock() { ::close(fd_); }

}  // namespace obsloc
