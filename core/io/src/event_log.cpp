// LCM event-log reading that reports and skips damage instead of stopping or trusting it.
//
// The event format (LCM's eventlog.c): a 4-byte sync word 0xEDA1DA01, then big-endian
// int64 event number, int64 timestamp, int32 channel length, int32 data length, then the
// channel name and the data.
#include "obsloc/io/event_log.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

namespace obsloc {
namespace {

constexpr std::uint32_t kSync = 0xEDA1DA01u;
constexpr std::int64_t kHeader = 4 + 8 + 8 + 4 + 4;

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}
std::int64_t be64(const unsigned char* p) {
  return static_cast<std::int64_t>((std::uint64_t{be32(p)} << 32) | std::uint64_t{be32(p + 4)});
}

}  // namespace

std::string EventLogDamage::describe(const std::string& path) const {
  if (at_end) {
    return fmt::format("{}: byte {}: {}; the log is truncated there (the last {} bytes are "
                       "ignored), {} whole events read before it",
                       path, offset, what, skipped, events_before);
  }
  return fmt::format("{}: byte {}: {}; skipped {} bytes to the next event, after {} whole events",
                     path, offset, what, skipped, events_before);
}

EventLogReader::EventLogReader(const std::string& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) {
    throw std::runtime_error(fmt::format("{}: cannot open ({})", path, std::strerror(errno)));
  }
  struct stat st {};
  const bool stat_ok = ::fstat(fd_, &st) == 0;
  if (!stat_ok || !S_ISREG(st.st_mode)) {
    const std::string why = stat_ok ? "not a regular file" : std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error(fmt::format("{}: cannot read ({})", path, why));
  }
  size_ = static_cast<std::int64_t>(st.st_size);
#ifdef POSIX_FADV_SEQUENTIAL
  ::posix_fadvise(fd_, 0, 0, POSIX_FADV_SEQUENTIAL);  // a hint only: read ahead
#endif
}

EventLogReader::~EventLogReader() {
  if (fd_ >= 0) ::close(fd_);
}

void EventLogReader::load_window(std::int64_t pos) {
  const auto want = static_cast<std::size_t>(std::min<std::int64_t>(
      static_cast<std::int64_t>(kWindow), std::max<std::int64_t>(size_ - pos, 0)));
  window_.resize(want);
  window_at_ = pos;
  std::size_t got = 0;
  while (got < want) {
    const ssize_t n = ::pread(fd_, window_.data() + got, want - got,
                              static_cast<off_t>(pos + static_cast<std::int64_t>(got)));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      throw std::runtime_error(fmt::format("{}: read error at byte {} ({})", path_,
                                           pos + static_cast<std::int64_t>(got),
                                           n < 0 ? std::strerror(errno) : "the file shrank"));
    }
    got += static_cast<std::size_t>(n);
  }
}

bool EventLogReader::read_at(std::int64_t pos, void* buf, std::size_t n) {
  if (pos < 0 || pos + static_cast<std::int64_t>(n) > size_) return false;
  if (n == 0) return true;
  const std::int64_t end = pos + static_cast<std::int64_t>(n);
  const auto window_end = window_at_ + static_cast<std::int64_t>(window_.size());
  if (pos < window_at_ || end > window_end) {
    if (n > kWindow) {  // an event's data larger than the window: read it directly
      window_.clear();
      window_.shrink_to_fit();
      window_at_ = 0;
      auto* out = static_cast<unsigned char*>(buf);
      std::size_t got = 0;
      while (got < n) {
        const ssize_t r = ::pread(fd_, out + got, n - got,
                                  static_cast<off_t>(pos + static_cast<std::int64_t>(got)));
        if (r < 0 && errno == EINTR) continue;
        if (r <= 0) {
          throw std::runtime_error(fmt::format("{}: read error at byte {} ({})", path_,
                                               pos + static_cast<std::int64_t>(got),
                                               r < 0 ? std::strerror(errno) : "the file shrank"));
        }
        got += static_cast<std::size_t>(r);
      }
      return true;
    }
    load_window(pos);
  }
  std::memcpy(buf, window_.data() + (pos - window_at_), n);
  return true;
}

std::int64_t EventLogReader::find_sync(std::int64_t from) {
  const unsigned char sync[4] = {0xED, 0xA1, 0xDA, 0x01};
  while (from >= 0 && from + 4 <= size_) {
    if (from < window_at_ || from + 4 > window_at_ + static_cast<std::int64_t>(window_.size())) {
      load_window(from);
    }
    const unsigned char* begin = window_.data() + (from - window_at_);
    const unsigned char* end = window_.data() + window_.size();
    const unsigned char* at = std::search(begin, end, sync, sync + 4);
    if (at != end) return window_at_ + (at - window_.data());
    // Not in this window: go on from its last 3 bytes (a sync word across the boundary).
    const std::int64_t window_end = window_at_ + static_cast<std::int64_t>(window_.size());
    if (window_end >= size_) return -1;
    from = window_end - 3;
    load_window(from);
  }
  return -1;
}

std::string EventLogReader::check_header(std::int64_t pos, bool* cut) {
  *cut = false;
  unsigned char h[kHeader];
  const std::int64_t left = size_ - pos;
  if (left < kHeader) {
    // A short tail: cut if what there is starts like a sync word.
    unsigned char s[4] = {0, 0, 0, 0};
    const auto n = static_cast<std::size_t>(std::min<std::int64_t>(left, 4));
    if (!read_at(pos, s, n)) return "unreadable";
    const unsigned char sync[4] = {0xED, 0xA1, 0xDA, 0x01};
    *cut = std::memcmp(s, sync, n) == 0;
    return *cut ? fmt::format("event header cut off ({} of {} bytes)", left, kHeader)
                : "bad sync word";
  }
  if (!read_at(pos, h, sizeof h)) return "unreadable";
  if (be32(h) != kSync) return fmt::format("bad sync word 0x{:08x}", be32(h));
  const auto channel_len = static_cast<std::int32_t>(be32(h + 20));
  const auto data_len = static_cast<std::int32_t>(be32(h + 24));
  if (channel_len <= 0 || channel_len >= kMaxChannel) {
    return fmt::format("impossible channel-name length {}", channel_len);
  }
  if (data_len < 0) return fmt::format("impossible data length {}", data_len);
  const std::int64_t need = kHeader + channel_len + std::int64_t{data_len};
  if (need > left) {
    *cut = true;
    return fmt::format("event claims {} bytes ({} of data), the file has {} from there", need,
                       data_len, left);
  }
  if (data_len > kMaxData) {
    return fmt::format("data length {} above the {} MiB an event may hold here (obsloc's "
                       "messages are a few KB)", data_len, kMaxData / (1024 * 1024));
  }
  std::string channel(static_cast<std::size_t>(channel_len), '\0');
  if (!read_at(pos + kHeader, channel.data(), channel.size())) return "unreadable";
  for (unsigned char ch : channel) {
    if (ch < 0x20 || ch > 0x7e) return "channel name is not printable text";
  }
  return "";
}

bool EventLogReader::next(EventLogEvent& ev) {
  if (pos_ >= size_) return false;
  bool cut = false;
  std::string why = check_header(pos_, &cut);
  if (!why.empty()) {
    // Damage: look for the next plausible event header.
    EventLogDamage d;
    d.offset = pos_;
    d.events_before = events_;
    d.what = why;
    std::int64_t from = pos_ + 1;
    std::int64_t good = -1;
    while (true) {
      const std::int64_t cand = find_sync(from);
      if (cand < 0) break;
      bool cand_cut = false;
      if (check_header(cand, &cand_cut).empty()) {
        good = cand;
        break;
      }
      from = cand + 1;
    }
    d.at_end = good < 0;
    d.skipped = (d.at_end ? size_ : good) - pos_;
    if (d.at_end && cut) d.what = "the last event is cut off: " + why;
    damage_.push_back(d);
    if (d.at_end) {
      pos_ = size_;
      return false;
    }
    pos_ = good;
  }
  unsigned char h[kHeader];
  if (!read_at(pos_, h, sizeof h)) return false;  // checked above: not reached
  const auto channel_len = static_cast<std::size_t>(be32(h + 20));
  const auto data_len = static_cast<std::size_t>(be32(h + 24));
  ev.offset = pos_;
  ev.eventnum = be64(h + 4);
  ev.timestamp = be64(h + 12);
  ev.channel.assign(channel_len, '\0');
  ev.data.resize(data_len);
  if (!read_at(pos_ + kHeader, ev.channel.data(), channel_len) ||
      (data_len > 0 && !read_at(pos_ + kHeader + static_cast<std::int64_t>(channel_len),
                                ev.data.data(), data_len))) {
    throw std::runtime_error(fmt::format("{}: read error at byte {}", path_, pos_));
  }
  pos_ += kHeader + static_cast<std::int64_t>(channel_len + data_len);
  ev.index = ++events_;
  return true;
}

}  // namespace obsloc
