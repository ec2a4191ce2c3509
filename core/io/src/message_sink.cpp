// Writing LCM event logs and publishing on a live bus.
#include "obsloc/io/message_sink.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>
#include <lcm/lcm-cpp.hpp>

#include "lcm_messages.hpp"
#include "obsloc/io/channels.hpp"

namespace obsloc {

MessageSink::MessageSink(const std::string& log_path, const std::string& lcm_url)
    : log_path_(log_path) {
  if (!log_path.empty()) {
    log_ = std::make_unique<lcm::LogFile>(log_path + ".part", "w");
    if (!log_->good()) {
      throw std::runtime_error(fmt::format("{}: cannot open the log for writing", log_path));
    }
  }
  if (!lcm_url.empty()) {
    lcm_ = std::make_unique<lcm::LCM>(lcm_url);
    if (!lcm_->good()) throw std::runtime_error(fmt::format("cannot open LCM at '{}'", lcm_url));
  }
}

MessageSink::~MessageSink() = default;

template <class Record>
void MessageSink::write(const Record& record, const char* channel) {
  const auto msg = to_message(record);
  const int size = msg.getEncodedSize();
  buffer_.resize(static_cast<std::size_t>(size));
  msg.encode(buffer_.data(), 0, size);
  write_bytes(channel != nullptr ? channel : channel::of(record), record.utime);
}

template void MessageSink::write(const RunMeta&, const char*);
template void MessageSink::write(const OdometryRecord&, const char*);
template void MessageSink::write(const RangeRecord&, const char*);
template void MessageSink::write(const TruthRecord&, const char*);
template void MessageSink::write(const EstimateRecord&, const char*);
template void MessageSink::write(const CommandRecord&, const char*);
template void MessageSink::write(const StatusRecord&, const char*);
template void MessageSink::write(const ReferenceRecord&, const char*);
template void MessageSink::write(const SwarmEstimateRecord&, const char*);
template void MessageSink::write(const SwarmTruthRecord&, const char*);
template void MessageSink::write(const SwarmCommandRecord&, const char*);

void MessageSink::write_bytes(const std::string& channel, std::int64_t utime) {
  const std::vector<std::uint8_t>& data = buffer_;
  if (log_) {
    lcm::LogEvent event;
    event.eventnum = event_number_++;
    event.timestamp = utime;
    event.channel = channel;
    event.datalen = static_cast<std::int32_t>(data.size());
    event.data = const_cast<std::uint8_t*>(data.data());
    if (log_->writeEvent(&event) != 0) {
      fail("writing the log failed");
    }
  }
  if (lcm_) lcm_->publish(channel, data.data(), static_cast<unsigned int>(data.size()));
}

void MessageSink::finish() {
  if (!log_) return;
  if (std::fflush(log_->getFilePtr()) != 0) fail("flushing the log failed");
  log_.reset();
  if (std::rename((log_path_ + ".part").c_str(), log_path_.c_str()) != 0) {
    throw std::runtime_error(fmt::format("{}: cannot move the finished log into place: {}",
                                         log_path_, std::strerror(errno)));
  }
}

void MessageSink::fail(const std::string& what) {
  // errno is the failed write's (ENOSPC on a full disk). The half-written .part is removed:
  // it would only take space, and a rerun writes the trial again.
  const int err = errno;
  log_.reset();
  std::remove((log_path_ + ".part").c_str());
  throw std::runtime_error(fmt::format("{}.part: {}: {}", log_path_, what, std::strerror(err)));
}

}  // namespace obsloc
