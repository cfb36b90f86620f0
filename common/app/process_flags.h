// What every process main shares around its configuration: parsing the command line under the
// exit convention (common/app/exit_codes.h), failing with the right exit code, --print-config,
// and turning the configuration's DDS and log sections into a node and a logger.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/checkpoint/checkpoint.h"
#include "common/core/status.h"
#include "common/dds/node.h"
#include "common/nav/dataset.h"
#include "common/nav/observation.h"
#include "proto/config.pb.h"

namespace atena::app {

// Parses argv; --help ends with the exit convention. Returns the code to exit with now (0 after
// --help, kExitUsage after a parse error, which CLI11 has printed), or nullopt to go on.
std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv);

// Prints "<process>: <message>" to stderr; returns ExitCodeFor(s).
int Fail(const std::string& process, const Status& s);

// Prints `d` reduced to the top-level `sections` a process uses, as text proto; returns 0.
int PrintConfig(const std::string& process, const proto::Deployment& d,
                const std::vector<std::string>& sections);

// The node a process runs on (domain: dds.domain, else $ATENA_DOMAIN_ID, else 0). `name` is
// "<binary> <id>"; its last word is the security identity unless dds.security_identity is set.
Result<dds::NodeOptions> ToNodeOptions(const proto::Dds& d, const std::string& name);

// Logs to `log.file`, else to `default_file` when given, else to stderr.
Status SetupLogging(const std::string& process, const proto::Log& log, const std::string& default_file = "");

// Errors (InvalidArgument) when the checkpoint's candidate-feature width differs from what the
// data produces.
Status CheckEncoderFits(const ObservationEncoder& enc, const LoadedPolicy& policy);

// The encoder the checkpoint was trained with over the dataset's objects and image features.
// Refused (InvalidArgument, naming `checkpoint` and what it needs): an image checkpoint without
// --features, an object-bag checkpoint given --features, a feature file of another D, and what
// CheckEncoderFits refuses.
// `memory_on`: the run gives the policy a house memory (agent.memory local|shared, atena-bench
// --memory). A memory checkpoint without one, and the reverse, is refused naming what to give.
Result<std::unique_ptr<ObservationEncoder>> MakeEncoder(const Dataset& ds, const LoadedPolicy& policy,
                                                        const std::string& checkpoint,
                                                        bool memory_on = false);

}  // namespace atena::app
