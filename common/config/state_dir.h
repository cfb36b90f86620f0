// The state directory: where a process writes what nobody named a path for (the console's log
// and journal, summaries) and what it keeps across runs, never the working directory.
#pragma once

#include <string>

#include "common/core/status.h"

namespace atena::config {

// `configured` when not empty, else $ATENA_STATE_DIR, else <source tree>/data/state (the
// repository's git-ignored data folder); absolute.
std::string ResolveStateDir(const std::string& configured);

// Creates `dir` and its parents. IoError naming the directory.
Status CreateStateDir(const std::string& dir);

// `configured` when not empty, else <state_dir>/<default_name>.
std::string PathOrDefault(const std::string& configured, const std::string& state_dir,
                          const std::string& default_name);

}  // namespace atena::config
