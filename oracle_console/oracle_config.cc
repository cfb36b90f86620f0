#include "oracle_console/oracle_config.h"

namespace atena {

OracleServiceOptions ToOracleServiceOptions(const proto::Oracle& o) {
  OracleServiceOptions s;
  s.labeler_id = o.id();
  s.status_period_s = o.status_period_s();
  s.journal_path = o.journal();
  s.resend_s = o.resend_s();
  s.grace_s = o.grace_s();
  return s;
}

console::DeskOptions ToDeskOptions(const proto::Console& c) {
  console::DeskOptions d;
  d.labeler_id = c.id();
  d.grace_s = c.grace_s();
  d.journal_path = c.journal();
  d.history = static_cast<size_t>(c.history());
  d.resend_s = c.resend_s();
  d.journal_compact_bytes = static_cast<uint64_t>(c.journal_compact_bytes());
  return d;
}

}  // namespace atena
