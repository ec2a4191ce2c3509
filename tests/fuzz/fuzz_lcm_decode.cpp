// libFuzzer target: decoding of every obsloc LCM type (lcmtypes/*.lcm) with decode_message()
// (core/io/src/lcm_messages.hpp), the path every received or logged message takes. The
// input is one message payload and is tried as each type (the 8-byte fingerprint picks at most
// one). decode_message() must not crash or throw; a decoded message must pass invalid_reason()
// without crashing, have the input's size, and re-encode to bytes that decode to themselves.
#include <cstddef>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "fuzz_common.hpp"
#include "lcm_messages.hpp"

#include "fuzz_lcm_includes.inc"

namespace {

// Types with an invalid_reason() overload (all but TRIAL_META and CONTROLLER_STATUS).
template <class Msg, class = void>
struct has_invalid_reason : std::false_type {};
template <class Msg>
struct has_invalid_reason<Msg, std::void_t<decltype(obsloc::invalid_reason(std::declval<const Msg&>()))>>
    : std::true_type {};

template <class Msg>
std::vector<std::uint8_t> encode(const Msg& m) {
  const int n = m.getEncodedSize();
  OBSLOC_FUZZ_CHECK(n > 0);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(n));
  OBSLOC_FUZZ_CHECK(m.encode(out.data(), 0, n) == n);
  return out;
}

template <class Msg>
void try_type(const std::uint8_t* data, std::size_t size) {
  Msg m;
  if (!obsloc::decode_message(data, size, m)) return;
  if constexpr (has_invalid_reason<Msg>::value) (void)obsloc::invalid_reason(m);
  OBSLOC_FUZZ_CHECK(static_cast<std::size_t>(m.getEncodedSize()) == size);
  const std::vector<std::uint8_t> once = encode(m);
  Msg again;
  OBSLOC_FUZZ_CHECK(obsloc::decode_message(once.data(), once.size(), again));
  OBSLOC_FUZZ_CHECK(encode(again) == once);
}

}  // namespace

void obsloc_fuzz::lcm_decode(const std::uint8_t* data, std::size_t size) {
#define OBSLOC_FUZZ_LCM_TYPE(t) try_type<obsloc::t>(data, size);
#include "fuzz_lcm_types.inc"
#undef OBSLOC_FUZZ_LCM_TYPE
}

OBSLOC_FUZZ_ENTRY(lcm_decode)
