// The ncurses front end of the oracle console: draws the desk (oracle_console/label_desk.h) and
// maps keys to actions through the keymap. Everything it shows comes from the LabelRequest (what
// the agent did); no ground truth is ever shown.
#pragma once

#include <string>
#include <vector>

#include "common/graph/graph_set.h"
#include "oracle_console/label_desk.h"

namespace atena::console {

enum class Mode { kQueue, kDetail, kHelp, kConfirmQuit };

// What the status line reports about the rest of the system (from Status samples).
struct SystemView {
  std::vector<std::string> learners;  // ids seen in the last few seconds
  uint64_t model_version = 0;
  double human_share = -1;  // < 0: unknown
  int domain = 0;
};

struct ViewState {
  Mode mode = Mode::kQueue;
  size_t selected = 0;
  std::string message;  // last action's outcome, shown above the status line
};

class Screen {
 public:
  // Initialises ncurses (colour only when the terminal has it and NO_COLOR is unset).
  Screen();
  ~Screen();
  Screen(const Screen&) = delete;
  Screen& operator=(const Screen&) = delete;
  // Next key, or -1 after `timeout_ms` without one (KEY_RESIZE is returned as a key).
  int ReadKey(int timeout_ms);
  void Draw(const LabelDesk& desk, const ViewState& view, const SystemView& sys, const GraphSet* graphs);

 private:
  void DrawQueue(const LabelDesk& desk, const ViewState& view, int top, int height);
  void DrawDetail(const QueuedRequest& q, const GraphSet* graphs, int top, int height);
  void DrawHelp();
  void DrawRecent(const LabelDesk& desk, int top, int height);
  void DrawStatus(const LabelDesk& desk, const SystemView& sys, const ViewState& view);
  bool color_ = false;
  bool utf8_ = true;
};

// Minimum terminal size the layout needs.
inline constexpr int kMinCols = 72, kMinRows = 22;

}  // namespace atena::console
