// A seeded random source whose draws are the same on every platform and standard library:
// std::mt19937_64 (fully specified by the standard) with obsloc's own uniform and normal
// transforms (the std:: distributions are implementation-defined).
#pragma once

#include <cstdint>
#include <random>

namespace obsloc {

// SplitMix64 finalizer: derives independent seeds from (seed, stream) pairs.
std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t stream);

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  // Uniform in [lo, hi).
  double uniform(double lo, double hi);
  // Normal with mean 0 and the given standard deviation (Marsaglia polar method).
  double normal(double stddev);

 private:
  double unit();  // uniform in [0, 1) with 53 random bits
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

// Named streams of one trial seed, so that controllers draw from their own stream and the
// truth and the noise stay the same whichever controller flies (paired trials). Injected
// sensor faults (faults.hpp) draw from their own stream, so turning one on changes nothing else.
enum class RngStream : std::uint64_t {
  kInitialTruth = 1,
  kSensorNoise = 2,
  kController = 3,
  kFaults = 4,
};

inline Rng make_rng(std::uint64_t trial_seed, RngStream stream) {
  return Rng(mix_seed(trial_seed, static_cast<std::uint64_t>(stream)));
}

}  // namespace obsloc
