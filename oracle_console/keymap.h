// The console's one keymap: the key handler, the help screen, `atena-console --print-keys` and
// the README's key list all read this table. No ctrl+s / ctrl+q (terminal flow control) or
// ctrl+z (job control) bindings.
#pragma once

#include <array>

namespace atena::console {

enum class Action {
  kSuccess,
  kFailure,
  kSkip,
  kUndo,
  kDown,
  kUp,
  kPageDown,
  kPageUp,
  kOpen,
  kBack,
  kHelp,
  kQuit
};

struct Binding {
  Action action;
  int keys[3];       // ncurses key codes (0 = unused slot)
  const char* name;  // how the help screen and the README spell the keys
  const char* help;
};

// ncurses codes, spelled out so that this header needs no curses.h.
inline constexpr int kKeyDown = 0402, kKeyUp = 0403, kKeyNextPage = 0522, kKeyPrevPage = 0523,
                     kKeyEnter = 0527, kKeyEscape = 27;

inline constexpr std::array<Binding, 12> kKeymap{{
    {Action::kSuccess, {'s', 0, 0}, "s", "success: the agent reached the goal"},
    {Action::kFailure, {'f', 0, 0}, "f", "failure: it did not"},
    {Action::kSkip, {' ', 0, 0}, "space", "skip: leave it for later or for another labeler"},
    {Action::kUndo, {'u', 0, 0}, "u", "undo the last decision while it is still pending"},
    {Action::kDown, {'j', kKeyDown, 0}, "j / down", "next episode"},
    {Action::kUp, {'k', kKeyUp, 0}, "k / up", "previous episode"},
    {Action::kPageDown, {kKeyNextPage, 0, 0}, "pgdn", "detail: scroll the evidence down; queue: a page down"},
    {Action::kPageUp, {kKeyPrevPage, 0, 0}, "pgup", "detail: scroll the evidence up; queue: a page up"},
    {Action::kOpen, {'\n', '\r', kKeyEnter}, "enter", "open the episode's detail"},
    {Action::kBack, {kKeyEscape, 0, 0}, "esc", "back to the queue"},
    {Action::kHelp, {'?', 0, 0}, "?", "this help"},
    {Action::kQuit, {'q', 0, 0}, "q", "quit (asks first while decisions are pending)"},
}};

// The action bound to `key`, or nullptr.
inline const Binding* Lookup(int key) {
  for (const auto& b : kKeymap)
    for (int k : b.keys)
      if (k != 0 && k == key) return &b;
  return nullptr;
}

}  // namespace atena::console
