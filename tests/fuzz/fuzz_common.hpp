// Shared by the fuzz targets. Each target is a function obsloc_fuzz::<name>(data, size); built
// with OBSLOC_FUZZ_LIBFUZZER it is also a libFuzzer entry point (tools/scripts/fuzz.sh), and
// obsloc_tests runs the same function on the committed corpus and regression inputs
// (tests/test_fuzz_inputs.cpp), so a fixed crash stays fixed without clang.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace obsloc_fuzz {

// A failed property. Not a std::exception, so the targets' catch-alls cannot swallow it.
struct Failure {
  std::string what;
};

// Under libFuzzer: print and abort (libFuzzer keeps the input). In obsloc_tests: throw.
[[noreturn]] inline void fail(const std::string& what) {
#ifdef OBSLOC_FUZZ_LIBFUZZER
  std::fprintf(stderr, "obsloc fuzz property failed: %s\n", what.c_str());
  std::abort();
#else
  throw Failure{what};
#endif
}

void config(const std::uint8_t* data, std::size_t size);
void flight_csv(const std::uint8_t* data, std::size_t size);
void lcm_decode(const std::uint8_t* data, std::size_t size);

}  // namespace obsloc_fuzz

#define OBSLOC_FUZZ_CHECK(cond)                                                                 \
  do {                                                                                          \
    if (!(cond))                                                                                \
      ::obsloc_fuzz::fail(std::string(__FILE__) + ":" + std::to_string(__LINE__) + ": " #cond); \
  } while (0)

// The libFuzzer entry point of a target (only in the fuzz build).
#ifdef OBSLOC_FUZZ_LIBFUZZER
#define OBSLOC_FUZZ_ENTRY(fn)                                                             \
  extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {     \
    ::obsloc_fuzz::fn(data, size);                                                        \
    return 0;                                                                             \
  }
#else
#define OBSLOC_FUZZ_ENTRY(fn)
#endif
