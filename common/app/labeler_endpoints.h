// The DDS endpoints every labeler opens — the scripted oracle (atena-oracle) and the console
// (atena-console): label requests in, labels out, the learner's label acks in, its heartbeat out,
// and for a console the other processes' heartbeats (it shows whether the learner is there).
#pragma once

#include <memory>

#include "common/core/status.h"
#include "common/dds/dds_channel.h"
#include "common/dds/node.h"
#include "common/service/messages.h"

namespace atena::app {

struct LabelerEndpoints {
  std::unique_ptr<dds::Node> node;  // owns the endpoints below
  dds::DdsReader<LabelRequestMsg>* requests = nullptr;
  dds::DdsWriter<LabelMsg>* labels = nullptr;
  dds::DdsWriter<StatusMsg>* status = nullptr;
  dds::DdsReader<LabelAckMsg>* label_acks = nullptr;
  dds::DdsReader<StatusMsg>* peers = nullptr;  // with_peers only
};

inline Result<LabelerEndpoints> OpenLabelerEndpoints(const dds::NodeOptions& options, bool with_peers) {
  LabelerEndpoints e;
  ATENA_ASSIGN_OR_RETURN(e.node, dds::Node::Create(options));
  dds::Node* n = e.node.get();
  ATENA_ASSIGN_OR_RETURN(e.requests, dds::DdsReader<LabelRequestMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(e.labels, dds::DdsWriter<LabelMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(e.status, dds::DdsWriter<StatusMsg>::Create(n));
  if (with_peers) {
    ATENA_ASSIGN_OR_RETURN(e.peers, dds::DdsReader<StatusMsg>::Create(n));
  }
  ATENA_ASSIGN_OR_RETURN(e.label_acks, dds::DdsReader<LabelAckMsg>::Create(n));
  return e;
}

}  // namespace atena::app
