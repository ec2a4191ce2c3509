// Controller construction by name.
#include "obsloc/app/controller_factory.hpp"

#include <stdexcept>

#include "obsloc/control/nmpc.hpp"
#include "obsloc/control/random_controller.hpp"

namespace obsloc {

std::unique_ptr<Controller> make_controller(const std::string& name, const Config& config,
                                            std::uint64_t trial_seed) {
  if (name == "random") {
    return std::make_unique<RandomController>(config.random, config.trial.dt, trial_seed);
  }
  if (name == "nmpc") return std::make_unique<NmpcController>(config.nmpc, config.trial.dt);
  throw std::invalid_argument("unknown controller '" + name + "' (expected random or nmpc)");
}

}  // namespace obsloc
