// What a durable learner's state is made of on disk, beside the log: the snapshot's model and
// counter parts (proto/learner_state.proto), and the fingerprint that ties a journal to the
// settings it was made under. The service composes the snapshot from these and from the parts its
// label requests (label_requests.h) and episode ledger (episode_ledger.h) save themselves.
#pragma once

#include <cstdint>
#include <string>

#include "common/adapt/adapter.h"
#include "common/nav/roles.h"
#include "learner/learner_options.h"
#include "proto/learner_state.pb.h"

namespace atena {

// What the learner's results depend on besides its inputs: a journal made under other settings
// must not be replayed under these.
uint64_t LearnerFingerprint(const model::Policy<float>& base, const adapt::AdaptConfig& adapt,
                            const adapt::SamplingConfig& sampling, const LearnerOptions& options);

// Whether a snapshot holds all the method's state (policy + MethodParams): the fresh-AdamW
// methods keep no optimiser state between episodes; TENT/FSTTA and a persistent optimiser do (their
// log is replayed from the start instead).
bool SnapshotsExact(const adapt::AdaptConfig& adapt);

// One model: its policy, method tensors, version, sampler position and history, collapse guard.
void SaveModel(const std::string& model_id, const LearnerCore& core, int episodes_routed,
               proto::ModelSnapshot* ms);
// Corruption (naming `what`) when a tensor or the guard does not fit the model.
Status RestoreModel(const proto::ModelSnapshot& ms, LearnerCore* core, int* episodes_routed,
                    const std::string& what);

void SaveCounters(const LearnerStats& st, proto::LearnerCounters* c);
void RestoreCounters(const proto::LearnerCounters& c, LearnerStats* st);

}  // namespace atena
