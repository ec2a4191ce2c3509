// Where a run's LCM messages go: an LCM event log (the format lcm-logger writes and
// lcm-logplayer and Python's lcm.EventLog read) and, optionally, a live LCM bus.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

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

  template <class Msg>
  void emit(const std::string& channel, std::int64_t utime, const Msg& msg) {
    const int size = msg.getEncodedSize();
    buffer_.resize(static_cast<std::size_t>(size));
    msg.encode(buffer_.data(), 0, size);
    write(channel, utime, buffer_);
  }

  // Closes the log and moves it to its final name.
  void finish();

 private:
  void write(const std::string& channel, std::int64_t utime, const std::vector<std::uint8_t>& data);
  [[noreturn]] void fail(const std::string& what);  // removes the .part, throws with strerror
  std::string log_path_;
  std::unique_ptr<lcm::LogFile> log_;
  std::unique_ptr<lcm::LCM> lcm_;
  std::vector<std::uint8_t> buffer_;
  std::int64_t event_number_ = 0;
};

}  // namespace obsloc
