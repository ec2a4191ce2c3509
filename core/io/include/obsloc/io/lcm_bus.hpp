// A live LCM bus carrying obsloc's records: publish a record on its channel, subscribe a
// handler to the records of a channel. Received messages are decoded and checked here; a
// message that does not decode, or decodes to non-finite or out-of-range values, never
// reaches a handler and is counted instead. The URL is LCM's (udpm://...?ttl=0 for
// processes on this machine, memq:// for nodes in one process).
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "obsloc/io/records.hpp"

namespace lcm {
class LCM;
}  // namespace lcm

namespace obsloc {

using WallClock = std::chrono::steady_clock;

// What a subscriber received and dropped, and what it published, per channel.
struct ChannelCounts {
  std::map<std::string, long> received;   // decoded, valid, used
  std::map<std::string, long> malformed;  // did not decode (or the decoder threw)
  std::map<std::string, long> invalid;    // decoded to non-finite / out-of-range values
  std::map<std::string, long> stale;      // older than what the subscriber already had
  std::map<std::string, long> published;
  long dropped() const;
  nlohmann::ordered_json to_json() const;
};

class LcmBus {
 public:
  // Throws std::runtime_error naming the URL if LCM cannot open it.
  explicit LcmBus(const std::string& url);
  ~LcmBus();
  LcmBus(const LcmBus&) = delete;
  LcmBus& operator=(const LcmBus&) = delete;

  template <class Record>
  using Handler = std::function<void(const Record&, const std::string& channel)>;

  // Ends its subscription when destroyed (or reset): a handler must not outlive its owner.
  class Subscription {
   public:
    Subscription() = default;
    Subscription(Subscription&& other) noexcept;
    Subscription& operator=(Subscription&& other) noexcept;
    ~Subscription();
    void reset();

   private:
    friend class LcmBus;
    struct Impl;
    std::unique_ptr<Impl> impl_;
  };

  // Publishes `record` on `channel` (nullptr: its own, channel::of()).
  template <class Record>
  void publish(const Record& record, const char* channel = nullptr);

  // Calls `on` with every valid record of type Record that arrives on `channel`; counts
  // malformed and invalid messages in counts.malformed / counts.invalid. `counts` must
  // outlive the subscription.
  template <class Record>
  [[nodiscard]] Subscription subscribe(const std::string& channel, ChannelCounts& counts,
                                       Handler<Record> on);

  // Waits for one message until `deadline` and handles it; false if none came in time.
  // Throws std::runtime_error when LCM reports an error.
  bool handle_one(WallClock::time_point deadline);
  // Handles every message already waiting; returns how many.
  int handle_pending();

  // The LCM handle, for tests and tools that speak raw LCM (e.g. to send malformed bytes).
  lcm::LCM& native() { return *lcm_; }

 private:
  std::unique_ptr<lcm::LCM> lcm_;
};

}  // namespace obsloc
