// Reading LCM event logs event by event, surviving damage: a log cut in the middle of an
// event, a corrupt event header (bad sync word, impossible channel or data length), or a
// stretch of garbage between events. lcm::LogFile skips a bad sync word silently, stops at
// the first impossible length, and allocates whatever length a header claims; this reader
// instead checks every header against the file, reports each damaged stretch (byte offset,
// how many whole events came before it, what was wrong, how many bytes were skipped) and
// goes on at the next plausible event header, so that nothing readable is lost. The file is
// read as a stream through a window of kWindow bytes (never mapped or loaded whole), so the
// memory a log takes is independent of its size: one event (at most kMaxData bytes of data)
// and the window.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace obsloc {

struct EventLogEvent {
  std::int64_t eventnum = 0;   // as recorded in the header
  std::int64_t timestamp = 0;  // as recorded in the header (us)
  std::string channel;
  std::vector<std::uint8_t> data;
  std::int64_t offset = 0;  // byte offset of the event's sync word in the file
  long index = 0;           // 1-based position among the whole events read
};

// One damaged stretch of a log.
struct EventLogDamage {
  std::int64_t offset = 0;   // first byte that is not part of a whole event
  long events_before = 0;    // whole events read before it
  std::int64_t skipped = 0;  // bytes skipped (to the next good event or to the end)
  bool at_end = false;       // true: nothing readable after it (a truncated log)
  std::string what;          // e.g. "bad sync word", "event cut off: ..."
  std::string describe(const std::string& path) const;  // one line, "path: byte N ..."
};

class EventLogReader {
 public:
  // Throws std::runtime_error "path: cannot open (strerror)" if the file cannot be opened.
  explicit EventLogReader(const std::string& path);
  ~EventLogReader();
  EventLogReader(const EventLogReader&) = delete;
  EventLogReader& operator=(const EventLogReader&) = delete;

  // The next whole event; false at the end of the file. Damage met on the way is appended
  // to damage().
  bool next(EventLogEvent& ev);

  const std::vector<EventLogDamage>& damage() const { return damage_; }
  // True if the file ends inside an event (or in garbage): damage().back().at_end.
  bool truncated() const { return !damage_.empty() && damage_.back().at_end; }
  std::int64_t file_size() const { return size_; }
  long events() const { return events_; }

  // Longest channel name accepted (LCM's own readers use the same bound).
  static constexpr std::int32_t kMaxChannel = 1000;
  // Most data an event may hold (16 MiB; obsloc's largest message, TRIAL_META with its
  // config, is a few KB). A header claiming more is damage, as an impossible length is: the
  // reader never allocates what a corrupt header claims.
  static constexpr std::int32_t kMaxData = 16 * 1024 * 1024;
  // Bytes read from the file at a time (the window headers and sync words are looked for in).
  static constexpr std::size_t kWindow = 1 << 20;

 private:
  // Why the event header at `pos` is not usable ("" if it is); *cut: the file ends inside it.
  std::string check_header(std::int64_t pos, bool* cut);
  // Copies the file's bytes [pos, pos + n) to buf; false if they are not all in the file.
  bool read_at(std::int64_t pos, void* buf, std::size_t n);
  // Loads the window with the file's bytes from `pos` (as many as there are, up to kWindow).
  void load_window(std::int64_t pos);
  std::int64_t find_sync(std::int64_t from);
  std::string path_;
  int fd_ = -1;
  std::vector<unsigned char> window_;  // the file's bytes [window_at_, window_at_ + size)
  std::int64_t window_at_ = 0;
  std::int64_t size_ = 0;
  std::int64_t pos_ = 0;
  long events_ = 0;
  std::vector<EventLogDamage> damage_;
};

}  // namespace obsloc
