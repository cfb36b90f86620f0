// Runs the project's binaries as child processes for end-to-end tests: argv in, output to a file,
// signals, and a bounded wait. Each test passes its own DDS domain through the environment.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace atena::testing {

double PeakRssMiB(pid_t pid);

class Process {
 public:
  Process() = default;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    StopSampler();
  }

  // Starts `bin` (a name in build/bin) with `args`; stdout+stderr go to `log`.
  bool Start(const std::string& bin, const std::vector<std::string>& args, const std::string& log,
             const std::vector<std::string>& extra_env = {}) {
    log_ = log;
    std::vector<std::string> argv_s{std::string(ATENA_BIN_DIR) + "/" + bin};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_s;
    for (char** e = environ; *e != nullptr; ++e) env_s.emplace_back(*e);
    env_s.insert(env_s.end(), extra_env.begin(), extra_env.end());
    std::vector<char*> envp;
    for (auto& e : env_s) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), envp.data());
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) return false;
    sampling_ = true;
    sampler_ = std::thread([this] {
      while (sampling_.load()) {
        const double hwm = testing::PeakRssMiB(pid_);  // -1 once it is a zombie: keep the last value
        if (hwm > peak_mib_.load()) peak_mib_.store(hwm);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    return true;
  }

  void Signal(int sig) {
    if (pid_ > 0 && !exited_) ::kill(pid_, sig);
  }

  // Exit code, or -1 when still running after `seconds` (the process is then killed), or
  // 128+signal when a signal ended it.
  int Wait(double seconds) {
    if (exited_) return code_;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (;;) {
      int status = 0;
      const pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        StopSampler();
        exited_ = true;
        code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        return code_;
      }
      if (std::chrono::steady_clock::now() > deadline) {
        ::kill(pid_, SIGKILL);
        ::waitpid(pid_, nullptr, 0);
        StopSampler();
        exited_ = true;
        code_ = -1;
        return code_;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  // Still running (not exited; an exit is not reaped here, so Wait still reports it).
  bool Running() const {
    if (pid_ <= 0 || exited_) return false;
    siginfo_t info{};
    return ::waitid(P_PID, static_cast<id_t>(pid_), &info, WEXITED | WNOHANG | WNOWAIT) == 0 &&
           info.si_pid == 0;
  }

  // SIGINT, then wait.
  int Stop(double seconds = 20) {
    Signal(SIGINT);
    return Wait(seconds);
  }

  pid_t pid() const { return pid_; }
  // The peak resident set of the process in MiB (VmHWM, read every 10 ms while it runs; -1 when
  // unknown). Not the rusage's ru_maxrss: posix_spawn runs the child on the parent's memory until
  // exec, and the kernel carries that memory's high-water mark into the child's ru_maxrss, so a
  // child of a large test process "peaked" at the test's own size (an agent of 230 MiB spawned
  // after a 50 MB flood reported 997 MiB).
  double PeakRssMiB() const;

  std::string Output() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

 private:
  pid_t pid_ = -1;
  void StopSampler() {
    sampling_ = false;
    if (sampler_.joinable()) sampler_.join();
  }
  std::atomic<double> peak_mib_{-1};
  std::atomic<bool> sampling_{false};
  std::thread sampler_;
  bool exited_ = false;
  int code_ = -1;
  std::string log_;
};

// VmHWM (peak resident set) of a running process in MiB, or -1.
inline double PeakRssMiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return -1;
}

inline double Process::PeakRssMiB() const {
  if (exited_) return peak_mib_.load();
  return std::max(peak_mib_.load(), testing::PeakRssMiB(pid_));
}

}  // namespace atena::testing
