// A JSON file read whole (campaign set-ups, sweep definitions, Slurm records).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace obsloc {

// Throws std::runtime_error naming the file when it cannot be read or is not valid JSON.
nlohmann::ordered_json read_json_file(const std::string& path);

}  // namespace obsloc
