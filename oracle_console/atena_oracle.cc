// atena-oracle: the scripted oracle for automated benchmarks. Answers LabelRequests from ground
// truth (the same dataset the agent streams), after a latency drawn per episode, with an optional
// label-flip rate; runs until SIGINT/SIGTERM.
#include <CLI/CLI.hpp>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/app/exit_codes.h"
#include "common/app/labeler_endpoints.h"
#include "common/app/process_flags.h"
#include "common/app/process_main.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "oracle_console/oracle_config.h"
#include "oracle_console/oracle_service.h"

namespace {

using atena::config::FlagTable;
const FlagTable kOracleFlags = atena::config::Concat(
    {atena::config::DataFlagRows(),
     {{"--flip-rate", "oracle.flip_rate", "Probability that an answer is the wrong label"},
      {"--latency-mean", "oracle.latency_mean_s",
       "Mean answer delay in seconds (exponential; 0 = immediate)"},
      {"--latency-max", "oracle.latency_max_s", "Cap on the answer delay in seconds"},
      {"--seed", "seed", "Experiment seed (as atena-bench --seeds): seeds flips and delays"},
      {"--id", "oracle.id", "Labeler id"},
      {"--summary", "oracle.summary",
       "Write the counters as JSON on exit (empty: <state-dir>/atena-oracle-<id>.summary.json)"},
      {"--resend", "oracle.resend_s", "Seconds between resends of an answer the learner has not confirmed"},
      {"--grace", "oracle.grace_s", "Seconds an answer waits (undo window) before it is sent"},
      {"--journal", "oracle.journal",
       "Decision journal: answers the learner has not confirmed are sent again after a restart "
       "(empty: <state-dir>/atena-oracle-<id>.journal)"}},
     atena::config::DdsFlagRows(),
     atena::config::LogFlagRows()});

namespace a = atena;

// What the configuration asks for, checked before the dataset is loaded (a bad value exits 2).
struct OraclePlan {
  a::OracleConfig oc;
  a::OracleServiceOptions oo;
  a::dds::NodeOptions node;
};

a::Result<OraclePlan> Plan(const a::app::ProcessMain& pm) {
  const a::proto::Deployment& cfg = pm.cfg();
  OraclePlan p;
  p.oc = a::config::ToOracleConfig(cfg.oracle(), cfg.seed());
  p.oo = a::ToOracleServiceOptions(cfg.oracle());
  ATENA_RETURN_IF_ERROR(a::ValidateOracleConfig(p.oc));
  ATENA_RETURN_IF_ERROR(a::config::ToDatasetSpec(cfg.data()).status());
  ATENA_ASSIGN_OR_RETURN(p.node, pm.NodeOptionsFor(p.oo.labeler_id));
  // Journaled by default, like the console: a killed oracle resends what the learner has not
  // confirmed instead of leaving those episodes waiting for a label until they time out.
  p.oo.journal_path = a::config::PathOrDefault(p.oo.journal_path, cfg.state_dir(),
                                               "atena-oracle-" + p.oo.labeler_id + ".journal");
  return p;
}

a::Status WriteSummary(const std::string& path, const a::OracleStats& s, const a::app::LabelerEndpoints& e) {
  nlohmann::json by_reason = nlohmann::json::object();
  for (const auto& [name, n] : s.rejected_by_reason) by_reason[name] = n;
  return a::WriteJsonFile(path,
                          {{"requests", s.requests},
                           {"answered", s.answered},
                           {"confirmed", s.confirmed},
                           {"ack_duplicate", s.ack_duplicate},
                           {"ack_unknown", s.ack_unknown},
                           {"resent", s.resent},
                           {"flipped", s.flipped},
                           {"withdrawn", s.withdrawn},
                           {"unknown", s.unknown},
                           {"rejected", e.requests->rejected() + e.label_acks->rejected()},
                           {"rejected_by_reason", by_reason}},
                          2);
}

a::Status Run(a::app::ProcessMain& pm, const OraclePlan& p) {
  const a::proto::Deployment& cfg = pm.cfg();
  ATENA_RETURN_IF_ERROR(pm.StartLogging("oracle"));
  ATENA_ASSIGN_OR_RETURN(auto ds, a::config::LoadData(cfg.data()));
  ATENA_ASSIGN_OR_RETURN(a::app::LabelerEndpoints e, a::app::OpenLabelerEndpoints(p.node, false));
  ATENA_ASSIGN_OR_RETURN(
      const a::OracleStats s,
      a::RunScriptedOracle(ds, cfg.data().split(), p.oc, p.oo,
                           a::OraclePorts{e.requests, e.labels, e.status, e.label_acks}, pm.stop()));
  std::printf(
      "%s: %ld requests, %ld answered (%ld flipped, %ld confirmed by the learner), %ld withdrawn, "
      "%ld unanswerable\n",
      p.oo.labeler_id.c_str(), s.requests, s.answered, s.flipped, s.confirmed, s.withdrawn, s.unknown);
  return WriteSummary(a::config::PathOrDefault(cfg.oracle().summary(), cfg.state_dir(),
                                               "atena-oracle-" + p.oo.labeler_id + ".summary.json"),
                      s, e);
}

}  // namespace

int main(int argc, char** argv) {
  atena::app::ProcessMain pm("atena-oracle",
                             "ATENA scripted oracle: answers label requests from ground truth over DDS");
  if (auto code = pm.Parse(kOracleFlags, argc, argv)) return *code;
  auto plan = Plan(pm);
  if (!plan.ok()) return pm.Exit(plan.status());
  if (pm.print_config()) return pm.PrintConfig({"data", "dds", "log", "oracle"});
  return pm.Exit(Run(pm, *plan));
}
