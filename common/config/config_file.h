// Reading and writing a deployment's configuration file (protobuf text format, schema in
// common/proto/config.proto).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "common/config/fields.h"
#include "common/core/status.h"
#include "proto/config.pb.h"

namespace atena::config {

// Parses `text` (named `name` in errors) into `out`. Parse errors are InvalidArgument
// "NAME:LINE:COL: ..." and name the field (unknown field, wrong type, bad enum name, a value out
// of its type's range, a field given twice). `origins` (may be null) gets "NAME:LINE" of every
// field the text sets.
Status ParseConfigText(const std::string& text, const std::string& name, pb::Message* out, Origins* origins);

// Loads a configuration file: ParseConfigText, then every relative path field ((atena.proto.path))
// is made relative to the file's directory. Errors: NotFound (no such file), IoError, and the
// parse errors above.
Status LoadConfigFile(const std::string& path, proto::Deployment* out, Origins* origins);

// Rewrites every set, relative, non-empty (atena.proto.path) field of `m` as `dir`/path.
void ResolveRelativePaths(pb::Message* m, const std::filesystem::path& dir);

// Sets every unset singular field to its schema default, creating every sub-message: the result
// states the whole configuration explicitly.
void FillDefaults(pb::Message* m);

// Clears the top-level sections (message fields) of `d` not named in `sections`; the top-level
// scalars (seed, state_dir) stay.
void KeepSections(proto::Deployment* d, const std::vector<std::string>& sections);

// `m` as text format (what --print-config prints; ParseConfigText reads it back to `m`).
std::string ConfigText(const pb::Message& m);

}  // namespace atena::config
