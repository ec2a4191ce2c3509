// A file written whole or not at all: filled under PATH.part and renamed to PATH once flushed
// and closed, so a failed or killed run (a full disk, an exception, SIGKILL) never leaves a
// half-written PATH. Used by every output a user reads: flight CSVs, replay's estimates.csv,
// metrics.json and replay.json.
#pragma once

#include <functional>
#include <ostream>
#include <string>
#include <string_view>

namespace obsloc {

// Calls `write` with a stream on PATH.part, then renames it to PATH. On any failure (a write
// error such as ENOSPC, the rename, or an exception thrown by `write`) PATH.part is removed:
// the system's reason is thrown as std::runtime_error naming PATH ("PATH: writing failed: No
// space left on device; nothing written"), an exception of `write` is rethrown as it is.
void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& write);

// The whole of `text` to `path`, as above.
void write_file_atomically(const std::string& path, std::string_view text);

}  // namespace obsloc
