#include "oracle_console/ui/screen.h"

#include <curses.h>
#include <langinfo.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <clocale>
#include <cmath>
#include <cstdlib>

#include "oracle_console/keymap.h"

namespace atena::console {

namespace {

enum Pair { kGood = 1, kBad = 2, kPend = 3, kDim = 4, kHead = 5 };

std::string Age(Clock::time_point since) {
  const long s = std::chrono::duration_cast<std::chrono::seconds>(Clock::now() - since).count();
  char buf[32];
  if (s < 60)
    std::snprintf(buf, sizeof(buf), "%lds", s);
  else
    std::snprintf(buf, sizeof(buf), "%ldm%02lds", s / 60, s % 60);
  return buf;
}

bool g_utf8 = true;

// Glyphs carry the meaning; colour only repeats it (colour-blind users, NO_COLOR).
const char* Glyph(const DecisionEntry& e) {
  switch (e.state) {
    case EntryState::kPending:
      return g_utf8 ? "…" : ".";
    case EntryState::kSent:  // written, not confirmed yet
      return g_utf8 ? "→" : ">";
    case EntryState::kConfirmed:
      if (e.outcome == LabelOutcome::kUnknown) return "?";
      if (e.outcome == LabelOutcome::kRejected) return "!";
      if (e.outcome == LabelOutcome::kDuplicate && !e.kept_ours) return g_utf8 ? "⊘" : "/";
      return e.success ? (g_utf8 ? "✓" : "+") : (g_utf8 ? "✗" : "x");
    case EntryState::kUndone:
      return g_utf8 ? "↶" : "<";
    case EntryState::kCancelled:
      return g_utf8 ? "⊘" : "/";
  }
  return "?";
}

}  // namespace

Screen::Screen() {
  std::setlocale(LC_ALL, "");
  // The glyphs need a UTF-8 locale; a bare "C"/"POSIX" environment gets C.UTF-8 (always present
  // on Debian) and, failing that, ASCII stand-ins.
  utf8_ = std::string(nl_langinfo(CODESET)) == "UTF-8";
  if (!utf8_ && std::setlocale(LC_CTYPE, "C.UTF-8") != nullptr)
    utf8_ = std::string(nl_langinfo(CODESET)) == "UTF-8";
  g_utf8 = utf8_;
  ::setenv("ESCDELAY", "25", 0);  // Esc must not wait a second for an escape sequence
  initscr();
  cbreak();
  noecho();
  keypad(stdscr, TRUE);
  curs_set(0);
  const char* no_color = std::getenv("NO_COLOR");
  color_ = has_colors() && (no_color == nullptr || *no_color == '\0');
  if (color_) {
    start_color();
    use_default_colors();
    init_pair(kGood, COLOR_GREEN, -1);
    init_pair(kBad, COLOR_RED, -1);
    init_pair(kPend, COLOR_YELLOW, -1);
    init_pair(kDim, COLOR_CYAN, -1);
    init_pair(kHead, COLOR_BLACK, COLOR_CYAN);
  }
}

Screen::~Screen() { endwin(); }

int Screen::ReadKey(int timeout_ms, int wake_fd) {
  // curses may hold typed-ahead keys that poll(2) cannot see: take those first.
  timeout(0);
  int k = getch();
  if (k != ERR) return k;
  pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {wake_fd, POLLIN, 0}};
  // EINTR (a resize's SIGWINCH) just ends the wait: the getch below returns KEY_RESIZE then.
  ::poll(fds, wake_fd >= 0 ? 2 : 1, timeout_ms);
  k = getch();
  return k == ERR ? -1 : k;
}

void Screen::DrawQueue(const LabelDesk& desk, const ViewState& view, int top, int height) {
  const auto q = desk.Queue();
  attron(A_BOLD);
  mvprintw(top, 0, "%-3s %-14s %-12s %8s %6s %8s", "", "episode", "agent", "entropy", "steps", "waiting");
  attroff(A_BOLD);
  if (q.empty()) {
    mvprintw(top + 2, 4, "No episodes waiting for a label.");
    return;
  }
  const int rows = height - 1;
  const size_t first = view.selected >= static_cast<size_t>(rows) ? view.selected - rows + 1 : 0;
  for (size_t i = first; i < q.size() && static_cast<int>(i - first) < rows; ++i) {
    const auto& r = q[i]->request;
    const bool sel = i == view.selected;
    if (sel) attron(A_REVERSE);
    mvprintw(top + 1 + static_cast<int>(i - first), 0, "%-3s %-14.14s %-12.12s %8.3f %6zu %8s",
             sel ? ">" : (q[i]->skipped ? "·" : ""), r.instr_id.c_str(), r.agent_id.c_str(), r.mean_entropy,
             r.step_confidence.size(), Age(q[i]->received).c_str());
    if (sel) attroff(A_REVERSE);
  }
}

// The instruction wrapped at `width`, as byte ranges of each line.
static std::vector<std::pair<size_t, size_t>> WrapRanges(const std::string& text, int width) {
  std::vector<std::pair<size_t, size_t>> lines;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && text[i] == ' ') ++i;
    if (i >= text.size()) break;
    size_t end = i, last_break = std::string::npos;
    int cols = 0;
    while (end < text.size() && text[end] != '\n' && cols < width) {
      if (text[end] == ' ') last_break = end;
      if ((static_cast<unsigned char>(text[end]) & 0xC0) != 0x80) ++cols;
      ++end;
    }
    if (end < text.size() && text[end] != '\n' && text[end] != ' ' && last_break != std::string::npos)
      end = last_break;
    lines.emplace_back(i, end);
    i = end + (end < text.size() && text[end] == '\n');
  }
  return lines;
}

void Screen::DrawInstruction(const LabelRequestMsg& r, const Evidence* ev, int top, int max_lines) {
  const int width = COLS - 2;
  int y = top;
  for (const auto& [b, e] : WrapRanges(r.instruction, width)) {
    if (y >= top + max_lines) break;
    move(y++, 1);
    // Highlighted words (naming what is visible at the stop) in bold and underlined, so that
    // the eye finds them without colour too.
    size_t i = b;
    while (i < e) {
      bool strong = false;
      size_t next = e;
      if (ev != nullptr)
        for (const Span& h : ev->highlights) {
          if (i >= h.begin && i < h.end) {
            strong = true;
            next = std::min(next, h.end);
          } else if (h.begin > i) {
            next = std::min(next, h.begin);
          }
        }
      if (strong) attron(A_BOLD | A_UNDERLINE | (color_ ? COLOR_PAIR(kGood) : 0));
      addnstr(r.instruction.c_str() + i, static_cast<int>(next - i));
      if (strong) attroff(A_BOLD | A_UNDERLINE | (color_ ? COLOR_PAIR(kGood) : 0));
      i = next;
    }
  }
}

void Screen::DrawEvidence(const Evidence& ev, int scroll, int top, int left, int height, int width) {
  const auto lines = EvidenceLines(ev, width - 1);
  const int n = static_cast<int>(lines.size());
  const bool scrolls = n > height;
  const int rows = scrolls ? height - 1 : height;  // the last row says where we are
  const int first = std::clamp(scroll, 0, std::max(0, n - rows));
  for (int k = 0; k < rows && first + k < n; ++k) {
    move(top + k, left);
    int used = 0;
    for (const auto& part : lines[first + k]) {
      if (used >= width - 1) break;
      if (part.strong) attron(A_BOLD | (color_ ? COLOR_PAIR(kGood) : 0));
      addnstr(part.text.c_str(), static_cast<int>(part.text.size()));
      if (part.strong) attroff(A_BOLD | (color_ ? COLOR_PAIR(kGood) : 0));
      used += static_cast<int>(part.text.size());
    }
  }
  if (scrolls) {
    if (color_) attron(COLOR_PAIR(kDim));
    mvprintw(top + height - 1, left, "-- lines %d-%d of %d: pgup/pgdn --", first + 1,
             std::min(n, first + rows), n);
    if (color_) attroff(COLOR_PAIR(kDim));
  }
}

void Screen::DrawMap(const LabelRequestMsg& r, const NavGraph& g, int top, int left, int height, int width) {
  // Top-down map of the scan's floor the agent stopped on: · viewpoints, S start, E stop, * path.
  std::vector<int> path;
  for (const auto& id : r.path_ids) path.push_back(g.index_of(id));
  const int last = path.empty() ? -1 : path.back();
  const double floor_z = last >= 0 ? g.position(last).z() : 0.0;
  double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
  std::vector<int> on_floor;
  for (int i = 0; i < g.size(); ++i) {
    if (std::abs(g.position(i).z() - floor_z) > 1.5) continue;  // one storey ≈ 3 m
    on_floor.push_back(i);
    x0 = std::min(x0, g.position(i).x());
    x1 = std::max(x1, g.position(i).x());
    y0 = std::min(y0, g.position(i).y());
    y1 = std::max(y1, g.position(i).y());
  }
  auto cell = [&](int v, int* cx, int* cy) {
    const auto& p = g.position(v);
    *cx = left + static_cast<int>((p.x() - x0) / std::max(1e-6, x1 - x0) * (width - 1));
    *cy = top + static_cast<int>((y1 - p.y()) / std::max(1e-6, y1 - y0) * (height - 1));
  };
  int cx, cy;
  if (color_) attron(COLOR_PAIR(kDim));
  for (int v : on_floor) {
    cell(v, &cx, &cy);
    mvaddstr(cy, cx, g_utf8 ? "·" : ".");
  }
  if (color_) attroff(COLOR_PAIR(kDim));
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i] < 0 || std::abs(g.position(path[i]).z() - floor_z) > 1.5) continue;
    cell(path[i], &cx, &cy);
    attron(A_BOLD);
    mvaddstr(cy, cx, i == 0 ? "S" : (i + 1 == path.size() ? "E" : "*"));
    attroff(A_BOLD);
  }
}

void Screen::DrawDetail(const QueuedRequest& q, const GraphSet* graphs, const Evidence* ev, int scroll,
                        int top, int height) {
  const auto& r = q.request;
  const int width = COLS - 2;
  attron(A_BOLD);
  mvprintw(top, 0, "%s  (agent %s, scan %s, weights v%lu)", r.instr_id.c_str(), r.agent_id.c_str(),
           r.scan.c_str(), static_cast<unsigned long>(r.policy_version));
  attroff(A_BOLD);
  const int instr_lines = std::min<int>(4, static_cast<int>(WrapRanges(r.instruction, width).size()));
  DrawInstruction(r, ev, top + 1, instr_lines);
  int y = top + 1 + instr_lines;
  std::string conf = "confidence per step:";
  for (float c : r.step_confidence) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), " %.2f", c);
    conf += buf;
  }
  mvprintw(y++, 1, "%.*s", width, conf.c_str());
  // The body: evidence beside the map on wide terminals, above it on narrow ones; the map gets
  // what is left and disappears (a one-line path instead) when too little is.
  const NavGraph* g = graphs ? graphs->find(r.scan) : nullptr;
  const int body_top = y + 1, body_h = top + height - body_top;
  if (body_h < 2) return;
  const bool side = COLS >= 110 && g != nullptr;
  const int map_w = side ? std::min(60, COLS * 2 / 5) : width;
  const int map_h = side ? body_h : (g != nullptr && body_h >= 10 ? std::max(4, body_h * 2 / 5) : 0);
  const int ev_w = side ? COLS - map_w - 2 : width;
  const int ev_h = side ? body_h : body_h - map_h - (map_h > 0 ? 1 : 0);
  if (ev != nullptr && ev_h > 0) DrawEvidence(*ev, scroll, body_top, 1, ev_h, ev_w);
  if (g != nullptr && map_h >= 4) {
    DrawMap(r, *g, side ? body_top : body_top + ev_h + 1, side ? COLS - map_w : 1, map_h, map_w - 1);
  } else if (ev == nullptr || !ev->has_map) {
    std::string path = "path:";
    for (const auto& id : r.path_ids) path += " " + id.substr(0, 6);
    mvprintw(top + height - 1, 1, "%.*s", width, path.c_str());
  }
}

void Screen::DrawRecent(const LabelDesk& desk, int top, int height) {
  mvprintw(top, 0, "last decisions:");
  int y = top + 1;
  for (const DecisionEntry* e : desk.Recent()) {
    if (y >= top + height) break;
    const bool open = e->state == EntryState::kPending || e->state == EntryState::kSent;
    const int pair = open ? kPend : (e->success ? kGood : kBad);
    if (color_) attron(COLOR_PAIR(pair));
    mvprintw(y, 1, "%s", Glyph(*e));
    if (color_) attroff(COLOR_PAIR(pair));
    mvprintw(y++, 3, "%-14.14s %-8s %.*s", e->instr_id.c_str(), e->success ? "success" : "failure",
             std::max(0, COLS - 30), EntryText(*e).c_str());
  }
}

void Screen::DrawHelp() {
  attron(A_BOLD);
  mvprintw(1, 2, "atena-console: label the episodes the agent was unsure of");
  attroff(A_BOLD);
  int y = 3;
  for (const auto& b : kKeymap) mvprintw(y++, 4, "%-10s %s", b.name, b.help);
  // The same glyphs as the decision list: ASCII stand-ins when the terminal has no UTF-8.
  mvprintw(y + 1, 2, "Decisions wait out the grace period (%s), then are sent and resent (%s) until the",
           g_utf8 ? "…" : ".", g_utf8 ? "→" : ">");
  mvprintw(y + 2, 2, "learner confirms them: %s success, %s failure, %s taken by another labeler,",
           g_utf8 ? "✓" : "+", g_utf8 ? "✗" : "x", g_utf8 ? "⊘" : "/");
  mvprintw(y + 3, 2, "? the learner did not know it (timed out). %s undone.", g_utf8 ? "↶" : "<");
  mvprintw(y + 4, 2, "Detail view: * marks objects the instruction names; pgup/pgdn scroll the evidence.");
  mvprintw(y + 6, 2, "Press esc or ? to go back.");
}

void Screen::DrawStatus(const LabelDesk& desk, const SystemView& sys, const ViewState& view) {
  std::string learners = sys.learners.empty() ? "none" : sys.learners[0];
  if (sys.learners.size() > 1) learners += " +" + std::to_string(sys.learners.size() - 1);
  // The share reached, beside the learner's budget when it routes by one; rollbacks only once any.
  char share[64] = "?";
  if (sys.human_share >= 0) {
    int n = std::snprintf(share, sizeof(share), "%.0f%%", 100 * sys.human_share);
    if (sys.human_budget >= 0)
      n += std::snprintf(share + n, sizeof(share) - n, " (budget %.0f%%)", 100 * sys.human_budget);
    if (sys.rollbacks > 0) std::snprintf(share + n, sizeof(share) - n, " | rollbacks %ld", sys.rollbacks);
  }
  // This labeler: time per decision and undo share (measured here), gold accuracy (the learner's).
  char me[96] = "";
  int m = 0;
  if (sys.median_decision_s >= 0)
    m += std::snprintf(me + m, sizeof(me) - m, " | %.1f s/decision | undo %.0f%%", sys.median_decision_s,
                       100 * sys.undo_rate);
  if (sys.gold_checked > 0)
    std::snprintf(me + m, sizeof(me) - m, " | gold %.0f%% of %ld%s", 100 * sys.gold_accuracy,
                  sys.gold_checked, sys.filtered ? " (filtered)" : "");
  if (color_) attron(COLOR_PAIR(kHead));
  mvprintw(LINES - 1, 0,
           " learner: %s | model v%lu | queue %zu | pending %zu | waiting %zu | confirmed %ld | %.1f/min | "
           "to humans %s%s ",
           learners.c_str(), static_cast<unsigned long>(sys.model_version), desk.Queue().size(),
           desk.pending(), desk.unconfirmed(), desk.labeled(), desk.labels_per_minute(Clock::now()), share,
           me);
  clrtoeol();
  if (color_) attroff(COLOR_PAIR(kHead));
  if (!view.message.empty()) mvprintw(LINES - 2, 0, "%.*s", COLS - 1, view.message.c_str());
}

void Screen::Draw(const LabelDesk& desk, const ViewState& view, const SystemView& sys, const GraphSet* graphs,
                  const Evidence* evidence) {
  erase();
  if (COLS < kMinCols || LINES < kMinRows) {
    mvprintw(0, 0, "terminal too small: %dx%d, need %dx%d", COLS, LINES, kMinCols, kMinRows);
    refresh();
    return;
  }
  if (view.mode == Mode::kHelp) {
    DrawHelp();
  } else if (sys.learners.empty() && desk.Queue().empty()) {
    mvprintw(LINES / 2 - 1, std::max(0, COLS / 2 - 20), "waiting for learner (DDS domain %d) ...",
             sys.domain);
    mvprintw(LINES / 2 + 1, std::max(0, COLS / 2 - 20), "? help   q quit");
  } else {
    // The detail view needs the rows more than the decision list does.
    int recent_h = std::min<int>(12, static_cast<int>(desk.options().history) + 1);
    if (view.mode == Mode::kDetail) recent_h = std::min(recent_h, std::max(3, LINES / 6));
    const int main_h = LINES - 3 - recent_h;
    const auto q = desk.Queue();
    if (view.mode == Mode::kDetail && view.selected < q.size())
      DrawDetail(*q[view.selected], graphs, evidence, view.scroll, 0, main_h);
    else
      DrawQueue(desk, view, 0, main_h);
    DrawRecent(desk, main_h + 1, recent_h);
  }
  if (view.mode == Mode::kConfirmQuit) {
    attron(A_BOLD);
    mvprintw(LINES - 2, 0,
             "%zu decision(s) not confirmed by the learner yet: journaled, sent on the next start. Quit? y/n",
             desk.pending() + desk.unconfirmed());
    attroff(A_BOLD);
  }
  DrawStatus(desk, sys, view);
  refresh();
}

}  // namespace atena::console
