// The ncurses front end of the oracle console (the Display of oracle_console/display.h): draws the
// desk (oracle_console/label_desk.h) and reads keys; the console's loop maps them to actions
// through the keymap. Everything it shows comes from the LabelRequest (what the agent did); no
// ground truth is ever shown.
#pragma once

#include "common/graph/graph_set.h"
#include "oracle_console/display.h"
#include "oracle_console/label_desk.h"

namespace atena::console {

class Screen final : public Display {
 public:
  // Initialises ncurses (colour only when the terminal has it and NO_COLOR is unset).
  Screen();
  ~Screen() override;
  Screen(const Screen&) = delete;
  Screen& operator=(const Screen&) = delete;
  // Next key, or -1 after `timeout_ms` without one (KEY_RESIZE is returned as a key).
  int ReadKey(int timeout_ms, int wake_fd) override;
  void Draw(const LabelDesk& desk, const ViewState& view, const SystemView& sys, const GraphSet* graphs,
            const Evidence* evidence) override;

 private:
  void DrawQueue(const LabelDesk& desk, const ViewState& view, int top, int height);
  void DrawDetail(const QueuedRequest& q, const GraphSet* graphs, const Evidence* ev, int scroll, int top,
                  int height);
  void DrawInstruction(const LabelRequestMsg& r, const Evidence* ev, int top, int max_lines);
  void DrawEvidence(const Evidence& ev, int scroll, int top, int left, int height, int width);
  void DrawMap(const LabelRequestMsg& r, const NavGraph& g, int top, int left, int height, int width);
  void DrawHelp();
  void DrawRecent(const LabelDesk& desk, int top, int height);
  void DrawStatus(const LabelDesk& desk, const SystemView& sys, const ViewState& view);
  bool color_ = false;
  bool utf8_ = true;
};

// Minimum terminal size the layout needs.
inline constexpr int kMinCols = 72, kMinRows = 22;

}  // namespace atena::console
