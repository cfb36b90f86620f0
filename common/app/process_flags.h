// Flags every process shares: the DDS node (domain, profiles, multi-host discovery server), the
// dataset (embedded world or real R2R/REVERIE files) and logging. Defaults are documented in the
// flags' help text and in the README.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "common/adapt/adapter.h"
#include "common/checkpoint/checkpoint.h"
#include "common/dds/node.h"
#include "common/nav/dataset.h"
#include "common/nav/observation.h"

namespace atena::app {

struct DdsFlags {
  int domain = -1;  // -1: $ATENA_DOMAIN_ID, else 0
  std::string profiles_file;
  std::string profile = "atena_loopback";
  std::string discovery_server;
};
void AddDdsFlags(CLI::App& app, DdsFlags* f);
Result<dds::NodeOptions> ResolveDds(const DdsFlags& f, const std::string& name);

struct DataFlags {
  std::string world, connectivity, train, val, bbox;
  std::string task = "r2r";
  std::string split = "val_unseen";
  int holdout = 0;
};
void AddDataFlags(CLI::App& app, DataFlags* f);
Result<Dataset> LoadData(const DataFlags& f);

// The adaptation hyperparameters atena-bench and atena-learner share (defaults: AdaptConfig's).
void AddAdaptFlags(CLI::App& app, adapt::AdaptConfig* ac);
// Errors when the checkpoint's candidate-feature width differs from what the data produces.
Status CheckEncoderFits(const ObservationEncoder& enc, const LoadedPolicy& policy);

struct LogFlags {
  std::string level = "info";
  std::string file;
};
void AddLogFlags(CLI::App& app, LogFlags* f);

}  // namespace atena::app
