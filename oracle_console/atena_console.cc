// atena-console: the oracle console. A person sees the queue of episodes the agent was unsure of
// (LabelRequests over DDS), opens one to read the instruction and see the path on a map of the
// building, and answers success or failure; answers wait out a grace period (undo) and are
// journaled before they are sent as Labels. Logs go to a file, never to the screen.
//   --print-keys   print the key list (the README's table) and exit
//   --scripted     no terminal: answer from ground truth like atena-oracle (benchmarks)
// The loop itself is ConsoleApp (oracle_console/console_app.h); this file parses flags and wires
// the DDS endpoints, the desk and the ncurses screen to it.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <optional>

#include "common/app/exit_codes.h"
#include "common/app/logging.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "oracle_console/console_app.h"
#include "oracle_console/keymap.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/oracle_service.h"
#include "oracle_console/ui/screen.h"

namespace {

namespace app = atena::app;
namespace console = atena::console;

// Everything the command line sets. A configuration file fills the same struct (flags override).
struct ConsoleFlags {
  console::DeskOptions desk;
  bool print_keys = false, scripted = false;
  app::DataFlags data;
  app::DdsFlags dds;
  app::LogFlags log;
  atena::OracleConfig oracle;  // --scripted only
  uint64_t seed = 1;           // --scripted only
};

// Parses the command line into `f`. Returns the exit code when the process ends here: 0 after
// --help, 2 (usage) for anything CLI11 refuses.
std::optional<int> ParseFlags(int argc, char** argv, ConsoleFlags* f) {
  CLI::App cli{"ATENA oracle console: label the episodes the agent was unsure of"};
  cli.footer(app::kExitCodeHelp);
  cli.add_option("--id", f->desk.labeler_id, "Labeler id (unique per console)");
  cli.add_option("--grace", f->desk.grace_s, "Seconds a decision waits in the outbox (undo)")
      ->capture_default_str();
  cli.add_option("--journal", f->desk.journal_path, "Decision journal (default: atena-console-<id>.journal)");
  cli.add_flag("--print-keys", f->print_keys, "Print the key list as a Markdown table and exit");
  cli.add_flag("--scripted", f->scripted,
               "Answer from ground truth without a terminal (needs --world or real data)");
  app::AddDataFlags(cli, &f->data);
  cli.add_option("--flip-rate", f->oracle.flip_rate, "--scripted: probability of a wrong label")
      ->capture_default_str();
  cli.add_option("--latency-mean", f->oracle.latency_mean_s, "--scripted: mean answer delay in seconds")
      ->capture_default_str();
  cli.add_option("--seed", f->seed, "--scripted: experiment seed")->capture_default_str();
  app::AddDdsFlags(cli, &f->dds);
  app::AddLogFlags(cli, &f->log);
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11's own exit codes (100+) would blur the convention: every usage error is 2.
    return cli.exit(e) == 0 ? app::kExitOk : app::kExitUsage;
  }
  return std::nullopt;
}

// The defaults that depend on other flags, then the checks no single flag can make.
atena::Status CompleteFlags(ConsoleFlags* f) {
  if (f->log.file.empty() && !f->scripted) f->log.file = "atena-console-" + f->desk.labeler_id + ".log";
  if (f->desk.journal_path.empty()) f->desk.journal_path = "atena-console-" + f->desk.labeler_id + ".journal";
  if (atena::Status st = console::ValidateDeskOptions(f->desk); !st.ok())
    return atena::Status::InvalidArgument(st.message());
  if (f->scripted && f->data.world.empty() && f->data.connectivity.empty())
    return atena::Status::InvalidArgument(
        "--scripted needs the dataset (--world DIR, or --connectivity with --train/--val)");
  return atena::Status::Ok();
}

int Fail(const atena::Status& s) {
  std::cerr << "atena-console: " << s.message() << "\n";
  return app::ExitCodeFor(s);
}

void PrintKeys() {
  std::printf("| key | action |\n|---|---|\n");
  for (const auto& b : console::kKeymap) std::printf("| `%s` | %s |\n", b.name, b.help);
}

int RunScripted(const ConsoleFlags& f, const atena::Dataset& ds, const atena::OraclePorts& ports,
                const std::atomic<bool>& stop) {
  atena::OracleConfig oc = f.oracle;
  oc.seed = atena::SeedsFor(f.seed).oracle;
  atena::OracleServiceOptions oo;
  oo.labeler_id = f.desk.labeler_id;
  auto run = atena::RunScriptedOracle(ds, f.data.split, oc, oo, ports, stop);
  if (!run.ok()) return Fail(run.status());
  const atena::OracleStats s = *run;
  std::printf("%s: %ld requests, %ld answered\n", oo.labeler_id.c_str(), s.requests, s.answered);
  return app::kExitOk;
}

int RunInteractive(const ConsoleFlags& f, const atena::Dataset* ds, int domain,
                   const atena::OraclePorts& ports, atena::Reader<atena::StatusMsg>* learner_status,
                   const std::atomic<bool>& stop) {
  auto desk = console::LabelDesk::Open(f.desk, console::Clock::now());
  if (!desk.ok()) return Fail(desk.status());
  for (const auto& w : (*desk)->warnings()) spdlog::warn("journal: {}", w);
  console::ConsoleAppOptions o;
  o.domain = domain;
  o.graphs = ds ? &ds->graphs : nullptr;
  console::Screen screen;  // restores the terminal when it goes, before anything is printed
  console::ConsoleApp loop(o, desk->get(), ports, learner_status, &screen);
  loop.Run(&stop);
  return app::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  app::SignalStop signals;  // first: before any thread
  ConsoleFlags f;
  f.desk.labeler_id = "console-" + std::to_string(::getpid());
  if (auto rc = ParseFlags(argc, argv, &f)) return *rc;
  if (f.print_keys) {
    PrintKeys();
    return app::kExitOk;
  }
  if (atena::Status st = CompleteFlags(&f); !st.ok()) return Fail(st);
  if (atena::Status st = app::SetupLogging("console", f.log.level, f.log.file); !st.ok()) return Fail(st);

  // The map needs the scans' connectivity; the labeler never needs (or sees) the episodes' goals.
  std::optional<atena::Dataset> ds;
  if (!f.data.world.empty() || !f.data.connectivity.empty()) {
    auto loaded = app::LoadData(f.data);
    if (!loaded.ok()) return Fail(loaded.status());
    ds = std::move(loaded).value();
  }

  auto nopt = app::ResolveDds(f.dds, "atena-console " + f.desk.labeler_id);
  if (!nopt.ok()) return Fail(nopt.status());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.status());
  auto rr = atena::dds::DdsReader<atena::LabelRequestMsg>::Create(node->get());
  auto lw = atena::dds::DdsWriter<atena::LabelMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  auto sr = atena::dds::DdsReader<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s : {rr.status(), lw.status(), sw.status(), sr.status()})
    if (!s.ok()) return Fail(s);
  const atena::OraclePorts ports{*rr, *lw, *sw};

  if (f.scripted) return RunScripted(f, *ds, ports, signals.flag());
  return RunInteractive(f, ds ? &*ds : nullptr, nopt->domain_id, ports, *sr, signals.flag());
}
