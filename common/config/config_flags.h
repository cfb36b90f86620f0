// Command-line flags over the configuration file: each flag is a row (flag, dotted field path,
// help) of a table; one helper registers the table's CLI11 options and, after parsing, writes
// the flags actually given into the Deployment by reflection, over what --config loaded. The
// help text shows the schema's default (and an enum's choices), read from the descriptor, so
// the flags cannot drift from the schema.
//
// Order of precedence, lowest first: schema default, --config FILE, flag.
#pragma once

#include <CLI/CLI.hpp>
#include <deque>
#include <string>
#include <vector>

#include "common/config/fields.h"
#include "common/core/status.h"
#include "proto/config.pb.h"

namespace atena::config {

struct FlagSpec {
  std::string flag;   // "--lambda"
  std::string field;  // "learner.adaptation.lambda"
  std::string help;   // what it means (the default is appended)
};
using FlagTable = std::vector<FlagSpec>;

// Rows shared by several processes (functions, not globals: the mains build their tables from
// them during static initialisation).
const FlagTable& DataFlagRows();   // --world, --connectivity, ... → data.*
const FlagTable& DdsFlagRows();    // --domain, --dds-profiles, ... → dds.*
const FlagTable& LogFlagRows();    // --log-level, --log-file → log.*
const FlagTable& AdaptFlagRows();  // --lambda, --delta, ... → learner.adaptation.*, learner.sampling.delta
FlagTable Concat(std::initializer_list<FlagTable> tables);

class ConfigFlags {
 public:
  // Registers --config, --print-config, --state-dir and the table's flags on `app`. Internal
  // error when a row names no field or a field twice (a bug in the table).
  Status Register(CLI::App& app, const FlagTable& table);
  // After app.parse(): the file (--config), then the flags given, then every unset field at its
  // default, state_dir resolved (not created), every path absolute, ranges checked. Errors:
  // InvalidArgument naming the file:line or the flag and the field; NotFound / IoError for a
  // configuration file that cannot be read.
  Result<proto::Deployment> Resolve() const;
  bool print_config() const { return print_; }
  // Where each field of the last Resolve() came from (for the callers' own checks' messages).
  const Origins& origins() const { return origins_; }
  // "--flag" for a field path when the table has one, else the path itself: what an error
  // message should tell the user to change.
  std::string FlagFor(const std::string& field) const;

 private:
  struct Bound {
    FlagSpec spec;
    const pb::FieldDescriptor* field = nullptr;
    CLI::Option* option = nullptr;
    std::string text;
    bool on = false;  // bool fields: the flag was given
  };
  std::deque<Bound> bound_;  // stable addresses: CLI11 writes into them
  std::string config_path_;
  bool print_ = false;
  mutable Origins origins_;
};

}  // namespace atena::config
