// The start-up every process main shares, in the order it must happen: the heap bound and the
// signal thread before any other thread exists, the command line over the configuration file
// under the exit convention (common/app/exit_codes.h), --print-config, the state directory and the
// log, the DDS node named "<binary> <id>". A main is then: Parse, check what it was given (a usage
// error exits 2 before any work), print the configuration or run, and Exit with the run's Status.
//   int main(int argc, char** argv) {
//     atena::app::ProcessMain pm("atena-x", "what it does");
//     if (auto code = pm.Parse(kFlags, argc, argv)) return *code;
//     ...
//     return pm.Exit(Run(pm));
//   }
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/app/signals.h"
#include "common/config/config_flags.h"
#include "common/core/status.h"
#include "common/dds/node.h"
#include "proto/config.pb.h"

namespace atena::app {

class ProcessMain {
 public:
  // `binary` ("atena-agent") prefixes every error the process prints.
  ProcessMain(std::string binary, const std::string& description);
  ProcessMain(const ProcessMain&) = delete;
  ProcessMain& operator=(const ProcessMain&) = delete;

  // For flags that are not configuration fields (add them before Parse).
  CLI::App& cli() { return cli_; }
  // Registers `flags`, parses argv and resolves the configuration. Returns the code to exit with
  // now (0 after --help; kExitUsage after a bad flag or configuration, printed), or nullopt.
  std::optional<int> Parse(const config::FlagTable& flags, int argc, char** argv);

  proto::Deployment& cfg() { return cfg_; }
  const proto::Deployment& cfg() const { return cfg_; }
  const config::ConfigFlags& flags() const { return flags_; }
  bool print_config() const { return flags_.print_config(); }
  // Prints the configuration reduced to `sections`; returns 0.
  int PrintConfig(const std::vector<std::string>& sections) const;
  // Creates the state directory and routes the log (`logger` names it: "agent").
  Status StartLogging(const std::string& logger, const std::string& default_file = "");
  // The node options for the participant "<binary> <id>" (checked: a bad domain or profile is a
  // usage error), and the node itself.
  Result<dds::NodeOptions> NodeOptionsFor(const std::string& id) const;
  Result<std::unique_ptr<dds::Node>> MakeNode(const std::string& id) const;

  const std::atomic<bool>& stop() const { return signals_.flag(); }
  int signal() const { return signals_.signal(); }  // which signal stopped it (0: none)
  const std::string& binary() const { return binary_; }
  // 0 for OK; else prints "<binary>: <message>" and returns ExitCodeFor(s).
  int Exit(const Status& s) const;

 private:
  std::string binary_;
  SignalStop signals_;  // constructed before any thread (see signals.h)
  CLI::App cli_;
  config::ConfigFlags flags_;
  proto::Deployment cfg_;
};

}  // namespace atena::app
