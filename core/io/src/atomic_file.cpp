// Writing through PATH.part on a file descriptor, so that the errno of a failing write(2)
// reaches the message (an std::ofstream only says that it failed).
#include "obsloc/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <streambuf>
#include <vector>

#include <fmt/format.h>

namespace obsloc {
namespace {

// A stream buffer on a file descriptor that keeps the errno of its first failing write.
class FdWriteBuf : public std::streambuf {
 public:
  explicit FdWriteBuf(int fd) : fd_(fd), buf_(1 << 16) { setp(buf_.data(), buf_.data() + buf_.size()); }
  int error() const { return err_; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return drain() ? 0 : -1; }

 private:
  bool drain() {
    if (err_ != 0) return false;
    const char* p = pbase();
    while (p < pptr()) {
      const ssize_t n = ::write(fd_, p, static_cast<std::size_t>(pptr() - p));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        err_ = n < 0 ? errno : EIO;
        return false;
      }
      p += n;
    }
    setp(buf_.data(), buf_.data() + buf_.size());
    return true;
  }
  int fd_;
  std::vector<char> buf_;
  int err_ = 0;
};

}  // namespace

void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
  const std::string part = path + ".part";
  const int fd = ::open(part.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw std::runtime_error(
        fmt::format("{}: cannot open {} for writing: {}", path, part, std::strerror(errno)));
  }
  bool open = true;
  auto fail = [&](const std::string& what, int err) {
    if (open) ::close(fd);
    ::unlink(part.c_str());
    throw std::runtime_error(
        fmt::format("{}: {}: {}; nothing written", path, what, std::strerror(err != 0 ? err : EIO)));
  };
  FdWriteBuf buf(fd);
  std::ostream out(&buf);
  try {
    write(out);
  } catch (...) {
    ::close(fd);
    ::unlink(part.c_str());
    throw;
  }
  out.flush();
  if (!out || buf.error() != 0) fail("writing failed", buf.error());
  // No fsync: the rename makes the file whole or absent for any reader after a crash of the
  // program; surviving a power cut is not asked, and an fsync a file doubled the time of a
  // campaign of cheap trials (300 random trials: 4.7 -> 10.1 s).
  open = false;
  if (::close(fd) != 0) fail("writing failed", errno);
  if (std::rename(part.c_str(), path.c_str()) != 0) {
    fail(fmt::format("cannot move {} into place", part), errno);
  }
}

void write_file_atomically(const std::string& path, std::string_view text) {
  write_file_atomically(path, [&](std::ostream& out) { out.write(text.data(), static_cast<std::streamsize>(text.size())); });
}

}  // namespace obsloc
