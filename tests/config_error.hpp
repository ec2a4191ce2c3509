// Test helper: the ConfigError message of loading `text` as the user file "user.yaml"
// ("" when it loads).
#pragma once

#include <string>

#include "obsloc/io/config.hpp"

namespace obsloc {

inline std::string error_of(const std::string& text) {
  try {
    load_config_text(text, "user.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace obsloc
