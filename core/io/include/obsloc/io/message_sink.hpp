// Where a run's messages go: an LCM event log (the format lcm-logger writes and
// lcm-logplayer and Python's lcm.EventLog read) and, optionally, a live LCM bus. Records
// (records.hpp) go in; the sink encodes them as obsloc's LCM messages.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "obsloc/io/records.hpp"

namespace lcm {
class LCM;
class LogFile;
}  // namespace lcm

namespace obsloc {

class MessageSink {
 public:
  // log_path: event log to write ("" for none); it is written under log_path + ".part" and
  // renamed into place by finish(), so a killed run never leaves a half log under the
  // final name. lcm_url: also publish there ("" for none).
  MessageSink(const std::string& log_path, const std::string& lcm_url);
  ~MessageSink();
  MessageSink(const MessageSink&) = delete;
  MessageSink& operator=(const MessageSink&) = delete;

  // Logs (and publishes) `record` on `channel` (nullptr: its own, channel::of()), with the
  // record's utime as the event's timestamp. Defined for every record type of records.hpp.
  template <class Record>
  void write(const Record& record, const char* channel = nullptr);

  // Closes the log and moves it to its final name.
  void finish();

 private:
  void write_bytes(const std::string& channel, std::int64_t utime);  // buffer_
  [[noreturn]] void fail(const std::string& what);  // removes the .part, throws with strerror
  std::string log_path_;
  std::unique_ptr<lcm::LogFile> log_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::vector<std::uint8_t> buffer_;
  std::int64_t event_number_ = 0;
};

}  // namespace obsloc
