// What a labeler (the scripted oracle, the console) reads and writes. Endpoints belong to the
// transport (a dds::Node or LocalTopics); the roles only borrow them.
#pragma once

#include "common/service/channel.h"
#include "common/service/messages.h"

namespace atena {

struct OraclePorts {
  Reader<LabelRequestMsg>* requests = nullptr;
  Writer<LabelMsg>* labels = nullptr;
  Writer<StatusMsg>* status = nullptr;  // may be null (no heartbeat)
  // The learner's confirmations. Null only where no learner can send them (tests of the loop
  // alone, or a learner from before LabelAck): a Label written then counts as confirmed, and
  // the screen says it was never acknowledged.
  Reader<LabelAckMsg>* label_acks = nullptr;
};

}  // namespace atena
