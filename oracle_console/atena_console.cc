// atena-console: the oracle console. A person sees the queue of episodes the agent was unsure of
// (LabelRequests over DDS), opens one to read the instruction and see the path on a map of the
// building, and answers success or failure; answers wait out a grace period (undo) and are
// journaled before they are sent as Labels. Logs go to a file, never to the screen.
//   --print-keys   print the key list (the README's table) and exit
//   --scripted     no terminal: answer from ground truth like atena-oracle (benchmarks), with
//                  this console's journal and (when given) grace
// The loop itself is ConsoleApp (oracle_console/console_app.h); this file parses flags and wires
// the DDS endpoints, the desk and the ncurses screen to it.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <optional>

#include "common/app/exit_codes.h"
#include "common/app/labeler_endpoints.h"
#include "common/app/process_flags.h"
#include "common/app/process_main.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/dds/dds_channel.h"
#include "common/nav/dataset.h"
#include "common/nav/experiment.h"
#include "oracle_console/console_app.h"
#include "oracle_console/keymap.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/oracle_config.h"
#include "oracle_console/oracle_service.h"
#include "oracle_console/ui/screen.h"

namespace {

namespace app = atena::app;
namespace console = atena::console;

using atena::config::FlagTable;
const FlagTable kConsoleFlags = atena::config::Concat(
    {{{"--id", "console.id", "Labeler id, unique per console (empty: console-<pid>)"},
      {"--grace", "console.grace_s",
       "Seconds a decision waits in the outbox (undo; --scripted: 0 unless given)"},
      {"--journal", "console.journal", "Decision journal (empty: <state-dir>/atena-console-<id>.journal)"},
      {"--resend", "console.resend_s", "Seconds between resends of a decision the learner has not confirmed"},
      {"--history", "console.history", "Decisions kept visible"}},
     atena::config::DataFlagRows(),
     {{"--flip-rate", "oracle.flip_rate", "--scripted: probability of a wrong label"},
      {"--latency-mean", "oracle.latency_mean_s", "--scripted: mean answer delay in seconds"},
      {"--seed", "seed", "--scripted: experiment seed"}},
     atena::config::DdsFlagRows(),
     atena::config::LogFlagRows()});

// What a run needs: the effective configuration, and what only the command line says.
struct ConsoleRun {
  atena::proto::Deployment cfg;
  console::DeskOptions desk;
  bool print_keys = false, scripted = false, print_config = false;
  bool grace_given = false;  // console.grace_s came from the file or a flag, not the default
};

// What only the command line says, beside the configuration.
void AddConsoleFlags(CLI::App& cli, ConsoleRun* r) {
  cli.add_flag("--print-keys", r->print_keys, "Print the key list as a Markdown table and exit");
  cli.add_flag("--scripted", r->scripted,
               "Answer from ground truth without a terminal (needs --world or real data)");
}

// Real data without episode files: what the interactive console shows needs only the scans'
// connectivity and the object boxes (the labeler never sees the episodes). Null otherwise.
const atena::proto::Data* MapsOnly(const atena::proto::Data& d) {
  const bool episodes = !d.train().empty() || !d.val().empty();
  return d.world().empty() && !d.connectivity().empty() && !episodes ? &d : nullptr;
}

// What a person is shown comes from every scan's map and objects, not just the configured split's:
// a learner may ask about any scan (another split, a held-out one). Episodes are not read.
atena::Result<atena::Dataset> LoadMapsAndObjects(const atena::proto::Data& d) {
  atena::Dataset ds;
  std::string connectivity = d.connectivity(), bbox = d.bbox();
  if (!d.world().empty()) {
    const atena::DatasetSpec w = atena::WorldSpec(d.world(), atena::config::ToTask(d.task()), {});
    connectivity = w.connectivity_dir;
    bbox = w.bbox;
  }
  ATENA_ASSIGN_OR_RETURN_WITH(auto graphs, atena::GraphSet::LoadDir(connectivity),
                              d.world().empty() ? "--connectivity" : "--world");
  ds.graphs = std::move(graphs);
  if (!bbox.empty()) {
    ATENA_ASSIGN_OR_RETURN_WITH(auto objects, atena::ObjectIndex::Load(bbox),
                                d.world().empty() ? "--bbox" : "--world");
    ds.objects = std::move(objects);
    ds.has_objects = true;
  }
  return ds;
}

// The defaults that depend on other fields (the id, the state directory), then the checks no
// single field can make.
atena::Status CompleteFlags(ConsoleRun* r) {
  atena::proto::Console& c = *r->cfg.mutable_console();
  if (c.id().empty()) c.set_id("console-" + std::to_string(::getpid()));
  c.set_journal(
      atena::config::PathOrDefault(c.journal(), r->cfg.state_dir(), "atena-console-" + c.id() + ".journal"));
  // The terminal is the screen: an interactive console logs to a file.
  if (r->cfg.log().file().empty() && !r->scripted)
    r->cfg.mutable_log()->set_file(
        atena::config::PathOrDefault("", r->cfg.state_dir(), "atena-console-" + c.id() + ".log"));
  r->desk = atena::ToDeskOptions(c);
  ATENA_RETURN_IF_ERROR(console::ValidateDeskOptions(r->desk));
  ATENA_RETURN_IF_ERROR(
      atena::ValidateOracleConfig(atena::config::ToOracleConfig(r->cfg.oracle(), r->cfg.seed())));
  const bool has_data = !r->cfg.data().world().empty() || !r->cfg.data().connectivity().empty();
  // A person needs only the maps and the objects; the scripted oracle needs the episodes too.
  if (has_data && (r->scripted || MapsOnly(r->cfg.data()) == nullptr))
    ATENA_RETURN_IF_ERROR(atena::config::ToDatasetSpec(r->cfg.data()).status());
  if (r->scripted && !has_data)
    return atena::Status::InvalidArgument(
        "--scripted needs the dataset (--world DIR, or --connectivity with --train/--val)");
  return atena::Status::Ok();
}

void PrintKeys() {
  std::printf("| key | action |\n|---|---|\n");
  for (const auto& b : console::kKeymap) std::printf("| `%s` | %s |\n", b.name, b.help);
}

atena::Status RunScripted(const ConsoleRun& r, const atena::Dataset& ds, const atena::OraclePorts& ports,
                          const std::atomic<bool>& stop) {
  const atena::OracleConfig oc = atena::config::ToOracleConfig(r.cfg.oracle(), r.cfg.seed());
  // The console's journal and grace, as an interactive console would use them; only the grace's
  // default differs (a script does not change its mind, so it waits only when asked to).
  atena::OracleServiceOptions oo;
  oo.labeler_id = r.desk.labeler_id;
  oo.journal_path = r.desk.journal_path;
  oo.grace_s = r.grace_given ? r.desk.grace_s : 0;
  oo.resend_s = r.desk.resend_s;
  oo.history = r.desk.history;
  ATENA_ASSIGN_OR_RETURN(const atena::OracleStats s,
                         atena::RunScriptedOracle(ds, r.cfg.data().split(), oc, oo, ports, stop));
  std::printf("%s: %ld requests, %ld answered, %ld confirmed by the learner\n", oo.labeler_id.c_str(),
              s.requests, s.answered, s.confirmed);
  return atena::Status::Ok();
}

atena::Status RunInteractive(const ConsoleRun& r, const atena::Dataset* ds, int domain,
                             const atena::OraclePorts& ports, atena::Reader<atena::StatusMsg>* learner_status,
                             const std::atomic<bool>& stop) {
  ATENA_ASSIGN_OR_RETURN(auto desk, console::LabelDesk::Open(r.desk, console::Clock::now()));
  for (const auto& w : desk->warnings()) spdlog::warn("journal: {}", w);
  console::ConsoleAppOptions o;
  o.domain = domain;
  o.graphs = ds ? &ds->graphs : nullptr;
  o.objects = ds ? ds->objects_or_null() : nullptr;
  o.summary_path = atena::config::PathOrDefault("", r.cfg.state_dir(),
                                                "atena-console-" + r.desk.labeler_id + ".labeler.json");
  console::Screen screen;  // restores the terminal when it goes, before anything is printed
  console::ConsoleApp loop(o, desk.get(), ports, learner_status, &screen);
  loop.Run(&stop);
  return atena::Status::Ok();
}

// The map needs the scans' connectivity; the labeler never needs (or sees) the episodes' goals;
// the scripted oracle reads them for the truth.
atena::Result<std::optional<atena::Dataset>> LoadForConsole(const ConsoleRun& r) {
  if (r.cfg.data().world().empty() && r.cfg.data().connectivity().empty())
    return std::optional<atena::Dataset>();
  ATENA_ASSIGN_OR_RETURN(
      auto loaded, r.scripted ? atena::config::LoadData(r.cfg.data()) : LoadMapsAndObjects(r.cfg.data()));
  return std::optional<atena::Dataset>(std::move(loaded));
}

atena::Status Run(app::ProcessMain& pm, const ConsoleRun& r) {
  ATENA_RETURN_IF_ERROR(pm.StartLogging("console"));
  ATENA_ASSIGN_OR_RETURN(std::optional<atena::Dataset> ds, LoadForConsole(r));
  ATENA_ASSIGN_OR_RETURN(atena::dds::NodeOptions node, pm.NodeOptionsFor(r.desk.labeler_id));
  ATENA_ASSIGN_OR_RETURN(app::LabelerEndpoints e, app::OpenLabelerEndpoints(node, true));
  const atena::OraclePorts ports{e.requests, e.labels, e.status, e.label_acks};
  if (r.scripted) return RunScripted(r, *ds, ports, pm.stop());
  return RunInteractive(r, ds ? &*ds : nullptr, node.domain_id, ports, e.peers, pm.stop());
}

}  // namespace

int main(int argc, char** argv) {
  app::ProcessMain pm("atena-console", "ATENA oracle console: label the episodes the agent was unsure of");
  ConsoleRun r;
  AddConsoleFlags(pm.cli(), &r);
  if (auto code = pm.Parse(kConsoleFlags, argc, argv)) return *code;
  r.cfg = pm.cfg();
  r.print_config = pm.print_config();
  r.grace_given = pm.flags().origins().count("console.grace_s") != 0;
  if (r.print_keys) {
    PrintKeys();
    return app::kExitOk;
  }
  if (atena::Status st = CompleteFlags(&r); !st.ok()) return pm.Exit(st);
  pm.cfg() = r.cfg;  // the completed configuration (id, journal, log file) is what the run uses
  if (auto node = pm.NodeOptionsFor(r.desk.labeler_id); !node.ok()) return pm.Exit(node.status());
  if (r.print_config) return pm.PrintConfig({"data", "dds", "log", "oracle", "console"});
  return pm.Exit(Run(pm, r));
}
