// A desk's half of the label exchange with the learner, shared by the console's loop and the
// scripted oracle: LabelAcks in (they confirm decisions), decisions whose grace has expired out
// (journaled as sent before they are written, so that a crash in between resends them), and
// sent, unconfirmed decisions written again until a LabelAck confirms them.
#pragma once

#include <string>

#include "oracle_console/label_desk.h"
#include "oracle_console/ports.h"

namespace atena::console {

struct LinkReport {
  int acks = 0;                                 // LabelAcks taken (every labeler's)
  int rejected = 0;                             // LabelAcks that failed to decode
  int sent = 0;                                 // decisions sent for the first time
  int resent = 0;                               // unconfirmed decisions written again
  int applied = 0, duplicate = 0, unknown = 0;  // confirmations, by the learner's outcome
  int refused = 0;    // confirmations saying the learner refuses this labeler's labels (kRejected)
  int unacked = 0;    // confirmed without a LabelAck (no channel)
  std::string error;  // the last write or journal error; "" none
};

// One turn of the exchange over `ports` (label_acks may be null: see OraclePorts).
LinkReport ExchangeLabels(LabelDesk* desk, const OraclePorts& ports, Clock::time_point now);

}  // namespace atena::console
