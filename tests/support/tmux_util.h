// Drives an interactive program in a detached tmux session, as a person at a terminal would:
// the screen is read with capture-pane and keys typed with send-keys. Each Tmux is its own
// session (killed with it), so several consoles can run side by side.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <regex>
#include <string>
#include <thread>

namespace atena::testing {

// `cmd`'s standard output (through /bin/sh).
inline std::string Shell(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  ::pclose(p);
  return out;
}

inline bool HaveTmux() { return !Shell("command -v tmux").empty(); }

class Tmux {
 public:
  explicit Tmux(std::string name, int width = 120, int height = 40)
      : name_(std::move(name)), width_(width), height_(height) {}
  Tmux(const Tmux&) = delete;
  Tmux& operator=(const Tmux&) = delete;
  ~Tmux() { Shell("tmux kill-session -t " + name_ + " 2>/dev/null"); }

  // Starts `cmd` (a shell command without single quotes) in the session's only pane.
  bool Start(const std::string& cmd) {
    return std::system(("tmux new-session -d -s " + name_ + " -x " + std::to_string(width_) + " -y " +
                        std::to_string(height_) + " '" + cmd + "'")
                           .c_str()) == 0;
  }
  std::string Screen() { return Shell("tmux capture-pane -p -t " + name_); }
  void Keys(const std::string& keys) { Shell("tmux send-keys -t " + name_ + " " + keys); }

  // Waits until `done(screen)` holds; returns whether it did (the last screen in `*last`).
  bool Await(const std::function<bool(const std::string&)>& done, double seconds,
             std::string* last = nullptr) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    std::string s;
    for (;;) {
      s = Screen();
      if (done(s) || std::chrono::steady_clock::now() >= deadline) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    const bool ok = done(s);
    if (last != nullptr) *last = std::move(s);
    return ok;
  }
  // Waits until the screen matches `re`; returns the screen (a test failure if it never does).
  std::string WaitFor(const std::string& re, double seconds) {
    const std::regex r(re);
    std::string s;
    if (!Await([&](const std::string& screen) { return std::regex_search(screen, r); }, seconds, &s))
      ADD_FAILURE() << name_ << ": screen never matched /" << re << "/:\n" << s;
    return s;
  }

  const std::string& name() const { return name_; }

 private:
  std::string name_;
  int width_, height_;
};

}  // namespace atena::testing
