// The live bus: lcm::LCM underneath, records on top, every received message checked.
#include "obsloc/io/lcm_bus.hpp"

#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>
#include <lcm/lcm-cpp.hpp>

#include "lcm_messages.hpp"
#include "obsloc/io/channels.hpp"

namespace obsloc {
namespace {

using std::chrono::duration_cast;
using std::chrono::nanoseconds;

bool wait_readable(int fd, WallClock::duration timeout) {
  const auto ns = std::max<std::int64_t>(0, duration_cast<nanoseconds>(timeout).count());
  timespec ts{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  pollfd p{fd, POLLIN, 0};
  const int r = ppoll(&p, 1, &ts, nullptr);
  if (r < 0) {
    if (errno == EINTR) return false;  // a signal: let the caller look at its stop flag
    throw std::runtime_error(fmt::format("LCM: poll failed: {}", std::strerror(errno)));
  }
  return r > 0;
}

void handle_or_throw(lcm::LCM& lcm) {
  if (lcm.handle() != 0) throw std::runtime_error("LCM: handle() failed");
}

// LCM drops a subscription's messages beyond its queue capacity (30 by default) while the
// handler is busy; a node that stalls briefly (an NMPC solve at --speed 10) must not lose them.
constexpr int kQueueCapacity = 10000;

}  // namespace

struct LcmBus::Subscription::Impl {
  lcm::LCM* lcm = nullptr;
  lcm::Subscription* subscription = nullptr;
  std::function<void(const lcm::ReceiveBuffer*, const std::string&)> on;
  ~Impl() {
    if (subscription != nullptr) lcm->unsubscribe(subscription);
  }
  // Through LCM's plain-function API on purpose: LCM's member-function overload calls the
  // handler through a run-time pointer-to-member, which GCC 12's -fsanitize=vptr
  // mis-instruments (a false "member access within null pointer" or a crash).
  static void dispatch(const lcm::ReceiveBuffer* rbuf, const std::string& channel, Impl* self) {
    self->on(rbuf, channel);
  }
};

LcmBus::Subscription::Subscription(Subscription&& other) noexcept = default;
LcmBus::Subscription& LcmBus::Subscription::operator=(Subscription&& other) noexcept = default;
LcmBus::Subscription::~Subscription() = default;
void LcmBus::Subscription::reset() { impl_.reset(); }

long ChannelCounts::dropped() const {
  long n = 0;
  for (const auto* m : {&malformed, &invalid, &stale})
    for (const auto& [k, v] : *m) n += v;
  return n;
}

nlohmann::ordered_json ChannelCounts::to_json() const {
  nlohmann::ordered_json j;
  j["received"] = received;
  j["malformed"] = malformed;
  j["invalid"] = invalid;
  j["stale"] = stale;
  j["dropped"] = dropped();
  j["published"] = published;
  return j;
}

LcmBus::LcmBus(const std::string& url) : lcm_(std::make_unique<lcm::LCM>(url)) {
  if (!lcm_->good()) {
    throw std::runtime_error(fmt::format(
        "cannot open LCM at '{}' (UDP multicast needs a route for 224.0.0.0/4; in a private "
        "network namespace: ip link set lo up; ip route add 224.0.0.0/4 dev lo)", url));
  }
}

LcmBus::~LcmBus() = default;

template <class Record>
void LcmBus::publish(const Record& record, const char* channel) {
  const auto msg = to_message(record);
  lcm_->publish(channel != nullptr ? channel : channel::of(record), &msg);
}

template <class Record>
LcmBus::Subscription LcmBus::subscribe(const std::string& channel, ChannelCounts& counts,
                                       Handler<Record> on) {
  using Msg = typename MessageOf<Record>::type;
  auto impl = std::make_unique<Subscription::Impl>();
  impl->lcm = lcm_.get();
  impl->on = [&counts, on = std::move(on)](const lcm::ReceiveBuffer* rbuf, const std::string& ch) {
    Msg m;
    if (!decode_message(rbuf->data, rbuf->data_size, m)) {
      ++counts.malformed[ch];
      return;
    }
    if (!invalid_reason(m).empty()) {
      ++counts.invalid[ch];
      return;
    }
    on(to_record(m), ch);
  };
  impl->subscription = lcm_->subscribeFunction(channel, &Subscription::Impl::dispatch, impl.get());
  impl->subscription->setQueueCapacity(kQueueCapacity);
  Subscription s;
  s.impl_ = std::move(impl);
  return s;
}

bool LcmBus::handle_one(WallClock::time_point deadline) {
  const auto now = WallClock::now();
  if (!wait_readable(lcm_->getFileno(), deadline > now ? deadline - now : WallClock::duration(0))) {
    return false;
  }
  handle_or_throw(*lcm_);
  return true;
}

int LcmBus::handle_pending() {
  int n = 0;
  while (wait_readable(lcm_->getFileno(), WallClock::duration(0))) {
    handle_or_throw(*lcm_);
    ++n;
  }
  return n;
}

#define OBSLOC_BUS_RECORD(R)                                                            \
  template void LcmBus::publish(const R&, const char*);                                 \
  template LcmBus::Subscription LcmBus::subscribe(const std::string&, ChannelCounts&, \
                                                  Handler<R>);
OBSLOC_BUS_RECORD(RunMeta)
OBSLOC_BUS_RECORD(OdometryRecord)
OBSLOC_BUS_RECORD(RangeRecord)
OBSLOC_BUS_RECORD(TruthRecord)
OBSLOC_BUS_RECORD(EstimateRecord)
OBSLOC_BUS_RECORD(CommandRecord)
OBSLOC_BUS_RECORD(StatusRecord)
OBSLOC_BUS_RECORD(ReferenceRecord)
OBSLOC_BUS_RECORD(SwarmEstimateRecord)
OBSLOC_BUS_RECORD(SwarmTruthRecord)
OBSLOC_BUS_RECORD(SwarmCommandRecord)
#undef OBSLOC_BUS_RECORD

}  // namespace obsloc
