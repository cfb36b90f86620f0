// The scripted oracle role (atena-oracle, atena-console --scripted): the console's front end for
// automated benchmarks. It runs the same LabelDesk as the ncurses console — queue, outbox (grace
// 0 by default), optional journal — but the "person" is ScriptedOracle: each queued request is
// decided from ground truth (the dataset the agent streams) after the oracle's latency, with its
// label-flip rate. Requests closed before their answer is due (labeled elsewhere, timed out) are
// dropped by the desk; a request is answered at most once.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <string>

#include "common/nav/dataset.h"
#include "common/nav/oracle.h"
#include "common/service/channel.h"
#include "common/service/heartbeat.h"
#include "common/service/messages.h"
#include "common/service/wakeup.h"
#include "oracle_console/label_desk.h"

namespace atena {

// What the oracle reads and writes. Endpoints belong to the transport (a dds::Node or LocalTopics);
// the role only borrows them. `status` may be null (no heartbeat).
struct OraclePorts {
  Reader<LabelRequestMsg>* requests = nullptr;
  Writer<LabelMsg>* labels = nullptr;
  Writer<StatusMsg>* status = nullptr;
};

struct OracleServiceOptions {
  std::string labeler_id = kRoleOracle;
  double status_period_s = 1.0;
  std::string journal_path;  // "" = none
};

struct OracleStats {
  long requests = 0, answered = 0, withdrawn = 0, unknown = 0, rejected = 0, flipped = 0;
};

class OracleService {
 public:
  // Pointers must outlive the service. Errors: bad options, unreadable journal.
  static Result<std::unique_ptr<OracleService>> Create(const ScriptedOracle* oracle, const GraphSet* graphs,
                                                       const OraclePorts& ports,
                                                       const OracleServiceOptions& options);
  ~OracleService();
  void Run(const std::atomic<bool>& stop);
  void Poll();
  OracleStats stats() const { return stats_; }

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
