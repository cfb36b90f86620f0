// The configuration's oracle and console sections → the oracle service's and the label desk's
// options (defaults equal; tested).
#pragma once

#include "oracle_console/label_desk.h"
#include "oracle_console/oracle_service.h"
#include "proto/config.pb.h"

namespace atena {

OracleServiceOptions ToOracleServiceOptions(const proto::Oracle& o);
// The id and journal as configured: atena-console fills their defaults (console-<pid>, a journal
// in the state directory) before converting.
console::DeskOptions ToDeskOptions(const proto::Console& c);

}  // namespace atena
