// The fuzz targets (tests/fuzz/) run on every committed input: the seed corpus (valid
// examples, and core/config/default.yaml for the config target) and the regression inputs (crashes libFuzzer found, fixed since). Same code as the
// libFuzzer build, compiled here with the project's compiler, so no clang is needed; in the
// sanitizer build the inputs also run under ASan + UBSan.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_common.hpp"

namespace obsloc {
namespace {

namespace fs = std::filesystem;
using TargetFn = void (*)(const std::uint8_t*, std::size_t);

std::vector<fs::path> inputs_of(const std::string& kind, const std::string& target) {
  std::vector<fs::path> out;
  const fs::path dir = fs::path(OBSLOC_SOURCE_DIR) / "tests" / "fuzz" / kind / target;
  if (kind == "corpus" && target == "fuzz_config") {  // the default itself, not a copy of it
    out.push_back(fs::path(OBSLOC_SOURCE_DIR) / "core" / "config" / "default.yaml");
  }
  if (!fs::is_directory(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t run_inputs(const std::string& kind, const std::string& target, TargetFn fn) {
  const auto files = inputs_of(kind, target);
  for (const fs::path& p : files) {
    std::ifstream in(p, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
    try {
      fn(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    } catch (const obsloc_fuzz::Failure& f) {
      ADD_FAILURE() << p.string() << ": " << f.what;
    }
  }
  return files.size();
}

struct Target {
  const char* name;
  TargetFn fn;
};
const Target kTargets[] = {{"fuzz_config", &obsloc_fuzz::config},
                           {"fuzz_flight_csv", &obsloc_fuzz::flight_csv},
                           {"fuzz_lcm_decode", &obsloc_fuzz::lcm_decode}};

TEST(FuzzInputs, SeedCorpusPassesEveryTarget) {
  for (const Target& t : kTargets) {
    SCOPED_TRACE(t.name);
    EXPECT_GT(run_inputs("corpus", t.name, t.fn), 0u) << "no seed corpus for " << t.name;
  }
}

TEST(FuzzInputs, RegressionInputsStayFixed) {
  for (const Target& t : kTargets) {
    SCOPED_TRACE(t.name);
    run_inputs("regressions", t.name, t.fn);
  }
}

// The harness itself can fail: a property violation surfaces as a test failure.
TEST(FuzzInputs, APropertyFailureIsReported) {
  EXPECT_THROW(obsloc_fuzz::fail("on purpose"), obsloc_fuzz::Failure);
}

}  // namespace
}  // namespace obsloc
