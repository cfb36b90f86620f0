// atena-oracle: the scripted oracle for automated benchmarks. Answers LabelRequests from ground
// truth (the same dataset the agent streams), after a latency drawn per episode, with an optional
// label-flip rate; runs until SIGINT/SIGTERM.
#include <CLI/CLI.hpp>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/app/exit_codes.h"
#include "common/app/heap.h"
#include "common/app/logging.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "oracle_console/oracle_config.h"
#include "oracle_console/oracle_service.h"

namespace {

int Fail(const atena::Status& s) { return atena::app::Fail("atena-oracle", s); }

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

}  // namespace

int main(int argc, char** argv) {
  atena::app::BoundHeapGrowth();
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA scripted oracle: answers label requests from ground truth over DDS"};
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, kOracleFlags); !st.ok()) return Fail(st);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  const atena::OracleConfig oc = atena::config::ToOracleConfig(cfg->oracle(), cfg->seed());
  atena::OracleServiceOptions oo = atena::ToOracleServiceOptions(cfg->oracle());
  if (auto st = atena::ValidateOracleConfig(oc); !st.ok()) return Fail(st);
  if (auto spec = atena::config::ToDatasetSpec(cfg->data()); !spec.ok()) return Fail(spec.status());
  if (flags.print_config())
    return atena::app::PrintConfig("atena-oracle", *cfg, {"data", "dds", "log", "oracle"});
  if (auto st = atena::config::CreateStateDir(cfg->state_dir()); !st.ok()) return Fail(st);
  const std::string summary_out = atena::config::PathOrDefault(
      cfg->oracle().summary(), cfg->state_dir(), "atena-oracle-" + oo.labeler_id + ".summary.json");
  // Journaled by default, like the console: a killed oracle resends what the learner has not
  // confirmed instead of leaving those episodes waiting for a label until they time out.
  oo.journal_path = atena::config::PathOrDefault(oo.journal_path, cfg->state_dir(),
                                                 "atena-oracle-" + oo.labeler_id + ".journal");

  auto st = atena::app::SetupLogging("oracle", cfg->log());
  if (!st.ok()) return Fail(st);
  auto ds = atena::config::LoadData(cfg->data());
  if (!ds.ok()) return Fail(ds.status());

  auto nopt = atena::app::ToNodeOptions(cfg->dds(), "atena-oracle " + oo.labeler_id);
  if (!nopt.ok()) return Fail(nopt.status());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.status());
  auto rr = atena::dds::DdsReader<atena::LabelRequestMsg>::Create(node->get());
  auto lw = atena::dds::DdsWriter<atena::LabelMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  auto ar = atena::dds::DdsReader<atena::LabelAckMsg>::Create(node->get());
  for (const atena::Status& s : {rr.status(), lw.status(), sw.status(), ar.status()})
    if (!s.ok()) return Fail(s);
  auto run = atena::RunScriptedOracle(*ds, cfg->data().split(), oc, oo,
                                      atena::OraclePorts{*rr, *lw, *sw, *ar}, signals.flag());
  if (!run.ok()) return Fail(run.status());
  const atena::OracleStats s = *run;
  std::printf(
      "%s: %ld requests, %ld answered (%ld flipped, %ld confirmed by the learner), %ld withdrawn, "
      "%ld unanswerable\n",
      oo.labeler_id.c_str(), s.requests, s.answered, s.flipped, s.confirmed, s.withdrawn, s.unknown);
  nlohmann::json by_reason = nlohmann::json::object();
  for (const auto& [name, n] : s.rejected_by_reason) by_reason[name] = n;
  st = atena::WriteJsonFile(summary_out,
                            {{"requests", s.requests},
                             {"answered", s.answered},
                             {"confirmed", s.confirmed},
                             {"ack_duplicate", s.ack_duplicate},
                             {"ack_unknown", s.ack_unknown},
                             {"resent", s.resent},
                             {"flipped", s.flipped},
                             {"withdrawn", s.withdrawn},
                             {"unknown", s.unknown},
                             {"rejected", (*rr)->rejected() + (*ar)->rejected()},
                             {"rejected_by_reason", by_reason}},
                            2);
  if (!st.ok()) return Fail(st);
  return atena::app::kExitOk;
}
