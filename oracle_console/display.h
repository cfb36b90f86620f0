// What the console's event loop (oracle_console/console_app.h) needs from a front end: draw the
// desk and read a key. The ncurses Screen (oracle_console/ui) is the real one; tests script a fake,
// so that the loop and the key handling run without a terminal. No curses here: key codes are the
// keymap's (oracle_console/keymap.h).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/graph/graph_set.h"
#include "oracle_console/evidence.h"
#include "oracle_console/label_desk.h"

namespace atena::console {

enum class Mode { kQueue, kDetail, kHelp, kConfirmQuit };

// What the status line reports about the rest of the system (from Status samples).
struct SystemView {
  std::vector<std::string> learners;  // ids seen in the last few seconds
  uint64_t model_version = 0;
  double human_share = -1;   // < 0: unknown
  double human_budget = -1;  // the learner's target share (budget routing); < 0: none
  long rollbacks = 0;        // the learner's collapse-guard rollbacks
  // This labeler as the learner judges it (its Status counters labeler/<id>/...): gold checks
  // answered and the share right; whether its labels are down-weighted or dropped.
  long gold_checked = -1;  // < 0: the learner runs no gold checks
  double gold_accuracy = 0;
  bool filtered = false;
  // This labeler as the console measures it (LabelerStats).
  double median_decision_s = -1;  // < 0: no decision timed yet
  double undo_rate = 0;
  int domain = 0;
};

struct ViewState {
  Mode mode = Mode::kQueue;
  size_t selected = 0;
  int scroll = 0;       // first evidence line shown in the detail view (PgUp/PgDn)
  std::string message;  // last action's outcome, shown above the status line
};

class Display {
 public:
  virtual ~Display() = default;
  // `graphs` may be null (no map); `evidence` is the selected request's in the detail view, else
  // null.
  virtual void Draw(const LabelDesk& desk, const ViewState& view, const SystemView& sys,
                    const GraphSet* graphs, const Evidence* evidence) = 0;
  // Next key, or -1 after `timeout_ms` without one or as soon as `wake_fd` (>= 0) is readable (a
  // new sample to draw). This wait is what paces the loop.
  virtual int ReadKey(int timeout_ms, int wake_fd) = 0;
};

}  // namespace atena::console
