// The one range check of every configuration: walks a message by reflection and refuses the
// first set value that breaks its field's declared constraint ((atena.proto.min), max,
// min_exclusive, max_exclusive, non_empty in common/proto/config.proto). Floating-point values
// must also be finite. Cross-field rules (e.g. FSTTA's lo <= hi) stay with the option structs'
// own Validate functions.
#pragma once

#include "common/config/fields.h"
#include "common/core/status.h"

namespace atena::config {

// InvalidArgument "ORIGIN: field.path: value V must be ..." where ORIGIN is where the value was
// set ("FILE:LINE" or "--flag", from `origins`); without an origin the message starts with the
// path.
Status ValidateRanges(const pb::Message& m, const Origins& origins);

}  // namespace atena::config
