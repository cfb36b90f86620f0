// The one typed channel seam the roles talk through. Two implementations: Fast DDS
// (common/dds/dds_channel.*) and in-process (common/service/local_channel.h). Role code sees only
// Writer<T> / Reader<T>, so the experiment runner, the tests and the deployed processes run the
// same logic.
//
// Contracts:
//  - Writer::Write publishes one sample; with KEEP_ALL it may block while the readers catch up
//    and returns an error only when the sample could not be queued (the caller retries or counts).
//  - Reader::TryTake never blocks. It returns nothing when empty, an error for a sample that
//    failed to decode or carried an unknown schema version (the reader already logged it; the
//    caller counts it), or the next sample. Instances disposed by the transport (a writer gone)
//    come back with `disposed` set and only the key fields filled; roles never dispose: state
//    changes travel as samples (LabelRequest.open).
//  - Reader::SetNotify installs a callback run (from the transport's thread) after a sample has
//    been enqueued; it must only wake a worker, never do work. Once SetNotify({}) has returned
//    the old callback is not running and will not run again (roles clear it when destroyed).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/core/status.h"

namespace atena {

template <typename T>
struct Received {
  T value;
  bool disposed = false;
  // Non-empty: the sample failed validation, and this says why; only its identity is filled
  // (for a Trajectory: agent, episode uid, instr_id). Delivered only for topics whose sender
  // waits for an answer (dds::WireOf<T>::kDeliverRejected): an agent must learn that its
  // episode was refused rather than wait out its timeout. Other readers get an error instead.
  std::string rejected;
};

template <typename T>
class Writer {
 public:
  virtual ~Writer() = default;
  virtual Status Write(const T& sample) = 0;
  // Readers currently matched (0 = nobody listening yet).
  virtual int matched() const = 0;
  // Blocks until every matched reader has acknowledged what was written (before a clean exit,
  // so that deleting the writer loses nothing). Error on timeout.
  virtual Status Flush(double timeout_s) = 0;
};

template <typename T>
class Reader {
 public:
  virtual ~Reader() = default;
  virtual std::optional<Result<Received<T>>> TryTake() = 0;
  virtual void SetNotify(std::function<void()> notify) = 0;
  // Writers currently matched.
  virtual int matched() const = 0;
  // ("rejected/<topic>/<reason>", count) for the samples this reader refused, by reason
  // (common/service/reject.h); nothing for a reader that cannot refuse (in-process).
  virtual void AppendRejected(std::vector<std::pair<std::string, double>>* out) const { (void)out; }
};

}  // namespace atena
