// Reading and writing files with errors that name the file (and, for JSON parse errors, the byte).
// Codes: NotFound for a missing file, IoError for what the OS refused, Corruption for bad JSON.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/core/status.h"

namespace atena {

Result<nlohmann::json> ReadJsonFile(const std::string& path);
// Writes atomically (temp file + rename, not fsync'ed) so a crash never leaves a half-written file.
Status WriteJsonFile(const std::string& path, const nlohmann::json& j, int indent = -1);
Result<std::string> ReadTextFile(const std::string& path);
// Temp file + rename: readers never see a half-written file. `durable` adds fsync of the file and
// of its directory, so that after a power loss it is the old file or the new one, never a torn
// mix (state files, checkpoints); bulk outputs (datasets, summaries) skip it for speed.
Status WriteFileAtomically(const std::string& path, const std::string& bytes, bool durable = true);

}  // namespace atena
