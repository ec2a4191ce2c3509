// libFuzzer target: the YAML configuration loader (core/io/src/config.cpp). Any text must load or
// throw ConfigError (which names file, line, key and value); a loaded configuration's merged
// YAML must load again to the very same YAML.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "fuzz_common.hpp"
#include "obsloc/io/config.hpp"

void obsloc_fuzz::config(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const obsloc::LoadedConfig loaded = obsloc::load_config_text(text, "fuzz.yaml");
    try {
      const obsloc::LoadedConfig again = obsloc::load_config_text(loaded.yaml, "merged.yaml");
      OBSLOC_FUZZ_CHECK(again.yaml == loaded.yaml);
    } catch (const obsloc::ConfigError& e) {
      obsloc_fuzz::fail(std::string("the merged YAML does not load again: ") + e.what());
    }
  } catch (const obsloc::ConfigError&) {
    // the documented error
  } catch (const std::exception& e) {
    obsloc_fuzz::fail(std::string("unexpected exception: ") + e.what());
  }
}

OBSLOC_FUZZ_ENTRY(config)
