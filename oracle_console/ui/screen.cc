#include "oracle_console/ui/screen.h"

#include <curses.h>
#include <langinfo.h>

#include <algorithm>
#include <clocale>
#include <cmath>
#include <cstdlib>

#include "oracle_console/keymap.h"

namespace atena::console {

namespace {

enum Pair { kGood = 1, kBad = 2, kPend = 3, kDim = 4, kHead = 5 };

std::vector<std::string> Wrap(const std::string& text, int width) {
  std::vector<std::string> lines;
  std::string line, word;
  auto flush_word = [&] {
    if (word.empty()) return;
    if (!line.empty() && static_cast<int>(line.size() + 1 + word.size()) > width) {
      lines.push_back(line);
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
    word.clear();
  };
  for (char c : text) {
    if (c == ' ' || c == '\n')
      flush_word();
    else
      word += c;
  }
  flush_word();
  if (!line.empty()) lines.push_back(line);
  return lines;
}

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

int Screen::ReadKey(int timeout_ms) {
  timeout(timeout_ms);
  const int k = getch();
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

void Screen::DrawDetail(const QueuedRequest& q, const GraphSet* graphs, int top, int height) {
  const auto& r = q.request;
  const int width = COLS - 2;
  attron(A_BOLD);
  mvprintw(top, 0, "%s  (agent %s, scan %s, weights v%lu)", r.instr_id.c_str(), r.agent_id.c_str(),
           r.scan.c_str(), static_cast<unsigned long>(r.policy_version));
  attroff(A_BOLD);
  int y = top + 1;
  for (const auto& line : Wrap(r.instruction, width)) {
    if (y >= top + 5) break;
    mvprintw(y++, 1, "%s", line.c_str());
  }
  std::string conf = "confidence per step:";
  for (float c : r.step_confidence) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), " %.2f", c);
    conf += buf;
  }
  mvprintw(y++, 1, "%.*s", width, conf.c_str());
  if (r.dataset == Task::kReverie)
    mvprintw(y++, 1, "object picked: %s", r.pred_obj_id < 0 ? "none" : std::to_string(r.pred_obj_id).c_str());
  // Top-down map of the scan's floor the agent stopped on: · viewpoints, S start, E stop, * path.
  const NavGraph* g = graphs ? graphs->find(r.scan) : nullptr;
  const int map_top = y + 1, map_h = top + height - map_top, map_w = width;
  if (g == nullptr || map_h < 4) {
    std::string path = "path:";
    for (const auto& id : r.path_ids) path += " " + id.substr(0, 6);
    mvprintw(map_top, 1, "%.*s", width, path.c_str());
    if (g == nullptr) mvprintw(map_top + 1, 1, "(no map: start the console with --world or --connectivity)");
    return;
  }
  std::vector<int> path;
  for (const auto& id : r.path_ids) path.push_back(g->index_of(id));
  const int last = path.empty() ? -1 : path.back();
  const double floor_z = last >= 0 ? g->position(last).z() : 0.0;
  double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
  std::vector<int> on_floor;
  for (int i = 0; i < g->size(); ++i) {
    if (std::abs(g->position(i).z() - floor_z) > 1.5) continue;  // one storey ≈ 3 m
    on_floor.push_back(i);
    x0 = std::min(x0, g->position(i).x());
    x1 = std::max(x1, g->position(i).x());
    y0 = std::min(y0, g->position(i).y());
    y1 = std::max(y1, g->position(i).y());
  }
  auto cell = [&](int v, int* cx, int* cy) {
    const auto& p = g->position(v);
    *cx = 1 + static_cast<int>((p.x() - x0) / std::max(1e-6, x1 - x0) * (map_w - 2));
    *cy = map_top + static_cast<int>((y1 - p.y()) / std::max(1e-6, y1 - y0) * (map_h - 1));
  };
  int cx, cy;
  if (color_) attron(COLOR_PAIR(kDim));
  for (int v : on_floor) {
    cell(v, &cx, &cy);
    mvaddstr(cy, cx, g_utf8 ? "·" : ".");
  }
  if (color_) attroff(COLOR_PAIR(kDim));
  for (size_t i = 0; i < path.size(); ++i) {
    if (path[i] < 0 || std::abs(g->position(path[i]).z() - floor_z) > 1.5) continue;
    cell(path[i], &cx, &cy);
    attron(A_BOLD);
    mvaddstr(cy, cx, i == 0 ? "S" : (i + 1 == path.size() ? "E" : "*"));
    attroff(A_BOLD);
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
  mvprintw(y + 1, 2, "Decisions wait out the grace period (…), then are sent and resent (→) until the");
  mvprintw(y + 2, 2, "learner confirms them: ✓ success, ✗ failure, ⊘ taken by another labeler,");
  mvprintw(y + 3, 2, "? the learner did not know it (timed out). ↶ undone.");
  mvprintw(y + 5, 2, "Press esc or ? to go back.");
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
  if (color_) attron(COLOR_PAIR(kHead));
  mvprintw(LINES - 1, 0,
           " learner: %s | model v%lu | queue %zu | pending %zu | waiting %zu | confirmed %ld | %.1f/min | "
           "to humans %s ",
           learners.c_str(), static_cast<unsigned long>(sys.model_version), desk.Queue().size(),
           desk.pending(), desk.unconfirmed(), desk.labeled(), desk.labels_per_minute(Clock::now()), share);
  clrtoeol();
  if (color_) attroff(COLOR_PAIR(kHead));
  if (!view.message.empty()) mvprintw(LINES - 2, 0, "%.*s", COLS - 1, view.message.c_str());
}

void Screen::Draw(const LabelDesk& desk, const ViewState& view, const SystemView& sys,
                  const GraphSet* graphs) {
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
    const int recent_h = std::min<int>(12, static_cast<int>(desk.options().history) + 1);
    const int main_h = LINES - 3 - recent_h;
    const auto q = desk.Queue();
    if (view.mode == Mode::kDetail && view.selected < q.size())
      DrawDetail(*q[view.selected], graphs, 0, main_h);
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
