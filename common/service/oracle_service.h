// The scripted oracle role: answers LabelRequests from ground truth (ScriptedOracle: the same
// dataset the agent streams), after the oracle's latency, with its label-flip rate. Requests
// withdrawn before their answer is due (labeled elsewhere, timed out) are dropped; a request is
// answered at most once.
#pragma once

#include <atomic>
#include <map>
#include <set>
#include <string>

#include "common/nav/oracle.h"
#include "common/service/ports.h"

namespace atena {

struct OracleServiceOptions {
  std::string labeler_id = "oracle";
  double status_period_s = 1.0;
};

struct OracleStats {
  long requests = 0, answered = 0, withdrawn = 0, unknown = 0, rejected = 0, flipped = 0;
};

class OracleService {
 public:
  // Pointers must outlive the service.
  OracleService(const ScriptedOracle* oracle, const GraphSet* graphs, const OraclePorts& ports,
                const OracleServiceOptions& options);
  void Run(const std::atomic<bool>& stop);
  void Poll();
  OracleStats stats() const { return stats_; }

 private:
  using Key = std::pair<std::string, uint64_t>;
  struct Due {
    LabelMsg label;
    std::chrono::steady_clock::time_point at;
  };
  void Handle(const LabelRequestMsg& r);
  void PublishStatus(bool force);

  const ScriptedOracle* oracle_;
  const GraphSet* graphs_;
  OraclePorts ports_;
  OracleServiceOptions options_;
  OracleStats stats_;
  Wakeup wake_;
  std::map<Key, Due> due_;
  std::set<Key> answered_;
  std::chrono::steady_clock::time_point last_status_{};
};

}  // namespace atena
