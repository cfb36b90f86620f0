#include "oracle_console/label_link.h"

#include "common/service/wakeup.h"

namespace atena::console {

namespace {

// Writes `l`; without an ack channel a write is all the confirmation there will be.
bool Write(LabelDesk* desk, const OraclePorts& ports, LabelMsg l, Clock::time_point now, LinkReport* r) {
  l.decided_unix_ms = UnixMs();
  Status st = ports.labels->Write(l);
  if (st.ok() && ports.label_acks == nullptr) {
    st = desk->ConfirmUnacked({l.agent_id, l.episode_uid}, now);
    if (st.ok()) ++r->unacked;
  }
  if (!st.ok())
    r->error = "label for " + l.agent_id + " episode " + std::to_string(l.episode_uid) + ": " + st.message();
  return st.ok();
}

}  // namespace

LinkReport ExchangeLabels(LabelDesk* desk, const OraclePorts& ports, Clock::time_point now) {
  LinkReport r;
  if (ports.label_acks != nullptr) {
    while (auto a = ports.label_acks->TryTake()) {
      if (!a->ok()) {
        ++r.rejected;
        continue;
      }
      if (a->value().disposed) continue;
      ++r.acks;
      const auto outcome = desk->OnAck(a->value().value, now);
      if (!outcome) continue;
      if (*outcome == LabelOutcome::kApplied) ++r.applied;
      if (*outcome == LabelOutcome::kDuplicate) ++r.duplicate;
      if (*outcome == LabelOutcome::kUnknown) ++r.unknown;
      if (*outcome == LabelOutcome::kRejected) ++r.refused;
    }
  }
  for (const LabelMsg& l : desk->Due(now)) {
    // Journaled first: a failed journal leaves it pending (tried again next turn); a failed
    // write leaves it sent (written again after resend_s).
    if (const Status st = desk->MarkSent({l.agent_id, l.episode_uid}, now); !st.ok()) {
      r.error = st.message();
      continue;
    }
    ++r.sent;
    Write(desk, ports, l, now, &r);
  }
  for (const LabelMsg& l : desk->TakeResends(now))
    if (Write(desk, ports, l, now, &r)) ++r.resent;
  return r;
}

}  // namespace atena::console
