// The scripted oracle role (atena-oracle, atena-console --scripted): the console's front end for
// automated benchmarks. It runs the same LabelDesk as the ncurses console — queue, outbox (grace
// 0 by default), optional journal — but the "person" is ScriptedOracle: each queued request is
// decided from ground truth (the dataset the agent streams) after the oracle's latency, with its
// label-flip rate. Requests closed before their answer is due (labeled elsewhere, timed out) are
// dropped by the desk; a request is answered once, and that answer written again until the
// learner confirms it (LabelAck), also after a restart when the service journals.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "common/nav/dataset.h"
#include "common/nav/oracle.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "common/service/wakeup.h"
#include "oracle_console/label_desk.h"
#include "oracle_console/ports.h"

namespace atena {

struct OracleServiceOptions {
  std::string labeler_id = kRoleOracle;
  double status_period_s = 1.0;
  std::string journal_path;  // "" = none (atena-oracle defaults it to its state directory)
  double grace_s = 0;        // a decision waits this long before it is sent (a script does not undo)
  double resend_s = 2.0;     // an unconfirmed label is written again this often
  size_t history = 10;       // finished decisions kept in memory
};

struct OracleStats {
  long requests = 0;                        // requests scheduled for an answer
  long answered = 0;                        // answers sent (first writes)
  long confirmed = 0;                       // answers the learner confirmed (any outcome)
  long ack_duplicate = 0, ack_unknown = 0;  // of those: already labelled / not waiting for a label
  long resent = 0;                          // writes of unconfirmed answers again
  long withdrawn = 0;                       // requests closed before their answer was due
  long unknown = 0;   // requests the ground truth cannot answer (unknown scan, viewpoint, episode)
  long rejected = 0;  // samples that failed to decode
  long flipped = 0;
  // Refused samples by topic and reason (rejected/<topic>/<reason>), at the end of the run.
  std::vector<std::pair<std::string, double>> rejected_by_reason;
};

class OracleService {
 public:
  // Refused samples by topic and reason: the readers' and the oracle's own (requests for an
  // episode, scan or viewpoint its ground truth does not have: rejected/label_request/unknown_id).
  std::vector<std::pair<std::string, double>> rejected_counters() const;
  // Pointers must outlive the service. Errors: bad options, unreadable journal.
  static Result<std::unique_ptr<OracleService>> Create(const ScriptedOracle* oracle, const GraphSet* graphs,
                                                       const OraclePorts& ports,
                                                       const OracleServiceOptions& options);
  ~OracleService();
  void Run(const std::atomic<bool>& stop);
  void Poll();
  OracleStats stats() const { return stats_; }
  const console::LabelDesk& desk() const { return *desk_; }
  size_t planned() const { return planned_.size(); }

 private:
  explicit OracleService(const OracleServiceOptions& options, Writer<StatusMsg>* status);
  void Schedule(const console::QueuedRequest& q, console::Clock::time_point now);
  void PublishStatus(bool force);

  const ScriptedOracle* oracle_ = nullptr;
  const GraphSet* graphs_ = nullptr;
  OraclePorts ports_;
  OracleServiceOptions options_;
  OracleStats stats_;
  Wakeup wake_;
  std::unique_ptr<console::LabelDesk> desk_;
  struct Planned {
    bool success;
    console::Clock::time_point at;
  };
  std::map<console::Key, Planned> planned_;  // decided by the script, waiting out its latency
  Heartbeat heartbeat_;
};

// The scripted oracle's whole run (atena-oracle, atena-console --scripted): ground truth from
// `ds`'s `split`, answers over `ports` until `stop`. Errors: unknown split, bad options/journal.
Result<OracleStats> RunScriptedOracle(const Dataset& ds, const std::string& split, const OracleConfig& oc,
                                      const OracleServiceOptions& options, const OraclePorts& ports,
                                      const std::atomic<bool>& stop);

}  // namespace atena
