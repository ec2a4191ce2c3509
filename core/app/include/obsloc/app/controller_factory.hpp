// Builds a controller by name from the configuration.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "obsloc/io/config.hpp"
#include "obsloc/control/controller.hpp"

namespace obsloc {

// name: "random" or "nmpc"; throws std::invalid_argument for anything else.
std::unique_ptr<Controller> make_controller(const std::string& name, const Config& config,
                                            std::uint64_t trial_seed);

}  // namespace obsloc
