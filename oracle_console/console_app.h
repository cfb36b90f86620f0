// The console's event loop (atena-console without --scripted): each turn it takes the
// LabelRequests and the learners' Status samples, takes the LabelAcks, sends the Labels whose
// grace has expired and resends the unconfirmed ones (oracle_console/label_link.h), sends
// its own heartbeat, draws, and waits up to `key_timeout_ms` for a key or a new sample, whichever
// comes first; a key it maps to an action
// through the keymap. The front end is a Display (ncurses in oracle_console/ui, a script in tests),
// and the time comes from an injectable clock, so that tests drive the whole loop without a
// terminal, a transport or real waiting.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "common/graph/graph_set.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "oracle_console/arrival_stats.h"
#include "oracle_console/display.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/labeler_stats.h"
#include "oracle_console/oracle_service.h"
#include "oracle_console/wake_fd.h"

namespace atena::console {

struct ConsoleAppOptions {
  int domain = 0;                            // shown while no learner is seen
  const GraphSet* graphs = nullptr;          // the scans' maps for the detail view; null: none
  const ObjectIndex* objects = nullptr;      // per-viewpoint object annotations (evidence); null: none
  double status_period_s = 1.0;              // own heartbeat
  double learner_fresh_s = 5.0;              // a learner is listed while its last Status is this recent
  int key_timeout_ms = 100;                  // the longest a turn waits for a key (and Stop() for Run)
  std::function<Clock::time_point()> clock;  // null: Clock::now
  // Where the labeler's figures (LabelerStats) go as JSON when the run ends; "" = nowhere.
  std::string summary_path;
};

enum class ConsoleExit { kQuit, kStopped };

class ConsoleApp {
 public:
  // Every pointer is borrowed and must outlive the app; `ports.status` and `learner_status` may be
  // null (no heartbeat, no learner shown). The desk's warnings (a damaged journal) are shown.
  ConsoleApp(const ConsoleAppOptions& options, LabelDesk* desk, const OraclePorts& ports,
             Reader<StatusMsg>* learner_status, Display* display);
  ~ConsoleApp();
  ConsoleApp(const ConsoleApp&) = delete;
  ConsoleApp& operator=(const ConsoleApp&) = delete;

  // Runs until the quit key (confirmed while decisions are pending or unconfirmed), Stop(), or
  // `also_stop` (a flag another party owns, e.g. atena::app::SignalStop's) is set; each is seen
  // within one turn. Unconfirmed decisions stay journaled for the next start.
  ConsoleExit Run(const std::atomic<bool>* also_stop = nullptr);
  // Safe from any thread, before or during Run.
  void Stop() { stop_.store(true); }

  const ViewState& view() const { return view_; }
  const SystemView& system() const { return sys_; }
  const LabelerStats& stats() const { return stats_; }
  const ArrivalStats& arrivals() const { return arrivals_; }

 private:
  Clock::time_point Now() const { return options_.clock ? options_.clock() : Clock::now(); }
  void TakeSamples(Clock::time_point now);
  void SendDue(Clock::time_point now);
  void Beat(Clock::time_point now);
  void FitView();
  // Applies one key; true when it ends the run.
  bool OnKey(int key);
  // The selected request's evidence in the detail view (built once per request), else null.
  const Evidence* SelectedEvidence();

  ConsoleAppOptions options_;
  LabelDesk* desk_;
  OraclePorts ports_;
  Reader<StatusMsg>* learner_status_;
  Display* display_;
  std::atomic<bool> stop_{false};
  ViewState view_;
  SystemView sys_;
  WakeFd wake_;  // poked by the readers' callbacks: the key wait ends when a sample arrives
  ArrivalStats arrivals_;
  std::map<std::string, Clock::time_point> learner_seen_;
  std::optional<Key> evidence_key_;
  Evidence evidence_;
  atena::Heartbeat heartbeat_;
  LabelerStats stats_;
};

}  // namespace atena::console
