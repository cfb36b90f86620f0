// atena-console: the oracle console. A person sees the queue of episodes the agent was unsure of
// (LabelRequests over DDS), opens one to read the instruction and see the path on a map of the
// building, and answers success or failure; answers wait out a grace period (undo) and are
// journaled before they are sent as Labels. Logs go to a file, never to the screen.
//   --print-keys   print the key list (the README's table) and exit
//   --scripted     no terminal: answer from ground truth like atena-oracle (benchmarks)
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <map>

#include "common/app/logging.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "oracle_console/keymap.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/oracle_service.h"
#include "oracle_console/ui/screen.h"

namespace {

using atena::console::Clock;

int Fail(const std::string& m) {
  std::cerr << "atena-console: " << m << "\n";
  return 1;
}

void PrintKeys() {
  std::printf("| key | action |\n|---|---|\n");
  for (const auto& b : atena::console::kKeymap) std::printf("| `%s` | %s |\n", b.name, b.help);
}

}  // namespace

int main(int argc, char** argv) {
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA oracle console: label the episodes the agent was unsure of"};
  atena::console::DeskOptions desk_opts;
  desk_opts.labeler_id = "console-" + std::to_string(::getpid());
  std::string connectivity;
  bool print_keys = false, scripted = false;
  atena::app::DataFlags data;
  atena::app::DdsFlags ddsf;
  atena::app::LogFlags logf;
  atena::OracleConfig oc;
  uint64_t seed = 1;
  app.add_option("--id", desk_opts.labeler_id, "Labeler id (unique per console)");
  app.add_option("--grace", desk_opts.grace_s, "Seconds a decision waits in the outbox (undo)")
      ->capture_default_str();
  app.add_option("--journal", desk_opts.journal_path,
                 "Decision journal (default: atena-console-<id>.journal)");
  app.add_flag("--print-keys", print_keys, "Print the key list as a Markdown table and exit");
  app.add_flag("--scripted", scripted,
               "Answer from ground truth without a terminal (needs --world or real data)");
  atena::app::AddDataFlags(app, &data);
  app.add_option("--flip-rate", oc.flip_rate, "--scripted: probability of a wrong label")
      ->capture_default_str();
  app.add_option("--latency-mean", oc.latency_mean_s, "--scripted: mean answer delay in seconds")
      ->capture_default_str();
  app.add_option("--seed", seed, "--scripted: experiment seed")->capture_default_str();
  atena::app::AddDdsFlags(app, &ddsf);
  atena::app::AddLogFlags(app, &logf);
  CLI11_PARSE(app, argc, argv);
  if (print_keys) {
    PrintKeys();
    return 0;
  }
  if (logf.file.empty() && !scripted) logf.file = "atena-console-" + desk_opts.labeler_id + ".log";
  auto st = atena::app::SetupLogging("console", logf.level, logf.file);
  if (!st.ok()) return Fail(st.message());
  if (desk_opts.journal_path.empty())
    desk_opts.journal_path = "atena-console-" + desk_opts.labeler_id + ".journal";
  st = atena::console::ValidateDeskOptions(desk_opts);
  if (!st.ok()) return Fail(st.message());

  // The map needs the scans' connectivity; the labeler never needs (or sees) the episodes' goals.
  std::optional<atena::Dataset> ds;
  if (!data.world.empty() || !data.connectivity.empty()) {
    auto loaded = atena::app::LoadData(data);
    if (!loaded.ok()) return Fail(loaded.message());
    ds = std::move(loaded).value();
  } else if (scripted) {
    return Fail("--scripted needs the dataset (--world DIR, or --connectivity with --train/--val)");
  }

  auto nopt = atena::app::ResolveDds(ddsf, "atena-console " + desk_opts.labeler_id);
  if (!nopt.ok()) return Fail(nopt.message());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.message());
  auto rr = atena::dds::DdsReader<atena::LabelRequestMsg>::Create(node->get());
  auto lw = atena::dds::DdsWriter<atena::LabelMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  auto sr = atena::dds::DdsReader<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s : {rr.status(), lw.status(), sw.status(), sr.status()})
    if (!s.ok()) return Fail(s.message());

  if (scripted) {
    oc.seed = atena::SeedsFor(seed).oracle;
    atena::OracleServiceOptions oo;
    oo.labeler_id = desk_opts.labeler_id;
    auto run =
        atena::RunScriptedOracle(*ds, data.split, oc, oo, atena::OraclePorts{*rr, *lw, *sw}, signals.flag());
    if (!run.ok()) return Fail(run.message());
    const atena::OracleStats s = *run;
    std::printf("%s: %ld requests, %ld answered\n", oo.labeler_id.c_str(), s.requests, s.answered);
    return 0;
  }

  auto desk = atena::console::LabelDesk::Open(desk_opts, Clock::now());
  if (!desk.ok()) return Fail(desk.message());
  for (const auto& w : (*desk)->warnings()) spdlog::warn("journal: {}", w);

  atena::console::ViewState view;
  atena::console::SystemView sys;
  sys.domain = nopt->domain_id;
  if (!(*desk)->warnings().empty()) view.message = "journal: " + (*desk)->warnings().front();
  std::map<std::string, Clock::time_point> learner_seen;
  Clock::time_point last_status{};
  {
    atena::console::Screen screen;
    bool quit = false;
    while (!quit && !signals.flag().load()) {
      const auto now = Clock::now();
      while (auto r = (*rr)->TryTake())
        if (r->ok() && !r->value().disposed) (*desk)->OnRequest(r->value().value, now);
      while (auto s = (*sr)->TryTake()) {
        if (!s->ok() || s->value().disposed || s->value().value.role != "learner") continue;
        const auto& m = s->value().value;
        learner_seen[m.id] = now;
        sys.model_version = m.model_version;
        sys.human_share = m.counter("human_share", -1);
      }
      sys.learners.clear();
      for (const auto& [id, t] : learner_seen)
        if (now - t < std::chrono::seconds(5)) sys.learners.push_back(id);
      for (atena::LabelMsg l : (*desk)->Due(now)) {
        l.decided_unix_ms = atena::UnixMs();
        atena::Status w = (*lw)->Write(l);
        if (w.ok()) w = (*desk)->MarkSent({l.agent_id, l.episode_uid}, now);
        if (!w.ok()) view.message = "not sent yet: " + w.message();
      }
      if (now - last_status > std::chrono::seconds(1)) {
        last_status = now;
        atena::StatusMsg s;
        s.id = desk_opts.labeler_id;
        s.role = "console";
        s.health = "ok";
        s.counters = {{"queue", static_cast<double>((*desk)->Queue().size())},
                      {"pending", static_cast<double>((*desk)->pending())},
                      {"labeled", static_cast<double>((*desk)->labeled())}};
        s.unix_ms = atena::UnixMs();
        (void)(*sw)->Write(s);
      }
      const auto queue = (*desk)->Queue();
      if (view.selected >= queue.size()) view.selected = queue.empty() ? 0 : queue.size() - 1;
      if (view.mode == atena::console::Mode::kDetail && queue.empty())
        view.mode = atena::console::Mode::kQueue;
      screen.Draw(**desk, view, sys, ds ? &ds->graphs : nullptr);

      const int key = screen.ReadKey(100);
      if (key < 0) continue;
      if (view.mode == atena::console::Mode::kConfirmQuit) {
        if (key == 'y' || key == 'Y') quit = true;
        view.mode = atena::console::Mode::kQueue;
        continue;
      }
      const atena::console::Binding* b = atena::console::Lookup(key);
      if (b == nullptr) continue;  // KEY_RESIZE and unbound keys: just redraw
      using atena::console::Action;
      const atena::console::QueuedRequest* sel =
          view.selected < queue.size() ? queue[view.selected] : nullptr;
      const atena::console::Key sel_key =
          sel ? atena::console::Key{sel->request.agent_id, sel->request.episode_uid} : atena::console::Key{};
      view.message.clear();
      switch (b->action) {
        case Action::kSuccess:
        case Action::kFailure: {
          if (sel == nullptr || view.mode == atena::console::Mode::kHelp) break;
          const bool success = b->action == Action::kSuccess;
          atena::Status d = (*desk)->Decide(sel_key, success, Clock::now());
          view.message =
              d.ok() ? sel->request.instr_id + (success ? ": success" : ": failure") + " (pending, u undoes)"
                     : d.message();
          view.mode = atena::console::Mode::kQueue;
          break;
        }
        case Action::kSkip:
          if (sel != nullptr) {
            atena::Status d = (*desk)->Skip(sel_key);
            view.message = d.ok() ? sel->request.instr_id + ": skipped" : d.message();
          }
          break;
        case Action::kUndo: {
          auto u = (*desk)->Undo(Clock::now());
          view.message = u.ok() ? "undone: back in the queue" : u.message();
          break;
        }
        case Action::kDown:
          if (view.selected + 1 < queue.size()) ++view.selected;
          break;
        case Action::kUp:
          if (view.selected > 0) --view.selected;
          break;
        case Action::kOpen:
          if (sel != nullptr) view.mode = atena::console::Mode::kDetail;
          break;
        case Action::kBack:
          view.mode = atena::console::Mode::kQueue;
          break;
        case Action::kHelp:
          view.mode = view.mode == atena::console::Mode::kHelp ? atena::console::Mode::kQueue
                                                               : atena::console::Mode::kHelp;
          break;
        case Action::kQuit:
          if ((*desk)->pending() > 0)
            view.mode = atena::console::Mode::kConfirmQuit;
          else
            quit = true;
          break;
      }
    }
  }
  spdlog::info("{}: labeled {} this session, {} pending at exit", desk_opts.labeler_id, (*desk)->labeled(),
               (*desk)->pending());
  return 0;
}
