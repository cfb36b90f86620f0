#include "oracle_console/oracle_config.h"

namespace atena {

OracleServiceOptions ToOracleServiceOptions(const proto::Oracle& o) {
  OracleServiceOptions s;
  s.labeler_id = o.id();
  s.status_period_s = o.status_period_s();
  s.journal_path = o.journal();
  return s;
}

}  // namespace atena
