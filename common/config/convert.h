// The effective configuration → the option structs the shared code takes. The proto defaults
// equal the structs' defaults (tests/common/config_test.cc checks every field), so a default
// Deployment converts to default-constructed structs. Role options (LearnerOptions, AgentOptions,
// OracleServiceOptions, DeskOptions) are converted in their own folders.
#pragma once

#include "common/adapt/adapter.h"
#include "common/adapt/feedback.h"
#include "common/memory/memory_store.h"
#include "common/nav/dataset.h"
#include "common/nav/experiment.h"
#include "common/nav/oracle.h"
#include "proto/config.pb.h"

namespace atena::config {

adapt::Method ToMethod(proto::Method m);
Task ToTask(proto::Data::Task t);
adapt::AdaptConfig ToAdaptConfig(const proto::Adaptation& a);
// `seed`: the deployment's experiment seed (the sampler's is derived from it).
adapt::SamplingConfig ToSamplingConfig(const proto::Sampling& s, uint64_t seed);
// For method atena+: each safeguard field `l` leaves unset takes the recipe's value
// (adapt::AtenaPlusRecipe), and unset sampling becomes the recipe's budget. Other methods:
// nothing changes.
void ApplyRecipe(const proto::Learner& l, adapt::AdaptConfig* a, adapt::SamplingConfig* s);
// `seed`: the deployment's experiment seed (the oracle's is derived from it).
OracleConfig ToOracleConfig(const proto::Oracle& o, uint64_t seed);

memory::MemoryBounds ToMemoryBounds(const proto::MemoryBounds& b);
ExperimentMemory ToExperimentMemory(proto::Bench::Memory m);
memory::MemoryMode ToMemoryMode(proto::Agent::Memory m);

// Errors (InvalidArgument): both or neither of world and connectivity given.
Result<DatasetSpec> ToDatasetSpec(const proto::Data& d);
// The dataset every process and atena-bench stream: ToDatasetSpec, LoadDataset, and the split
// must exist (NotFound otherwise); loading errors keep their codes.
Result<Dataset> LoadData(const proto::Data& d);

}  // namespace atena::config
