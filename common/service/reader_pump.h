// A reader whose samples are taken off the transport as they arrive, by a thread of its own, into
// a bounded queue that the role drains when it likes.
//
// Why: a DDS reader's history is shared by every writer of the topic, and a KEEP_ALL history
// refuses samples once an instance holds its limit. The agent drains its acks only between
// episodes and in its sync waits; a peer writing acks under the agent's id (in plain mode anyone
// can) filled the history in between, the learner's acks were then refused for want of room and
// repaired only on its writer's heartbeats, against the peer's own repairs: 10,000 acks, paced,
// stalled a sync agent for 120 s and made it fail (in the hostile-participant flood of
// tests/system/hostile_process_test.cc). Taken at once and sifted by `keep`, the history stays
// nearly empty, and what a peer sends costs a decode, not a slot.
//
// Samples the source refused (error results) are dropped here: the source has counted them, and
// queued they would take the room of good ones. At most `max_queued` kept samples wait; beyond,
// the oldest is dropped and counted as rejected/<topic>/resource_limit (an ack lost that way is
// answered again when the outbox resends its episode; of Weights only the newest set matters).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/service/channel.h"
#include "common/service/reject.h"

namespace atena {

template <typename T>
class ReaderPump final : public Reader<T> {
 public:
  // Called on the pump's thread: true keeps the sample; false drops it, counted under *why unless
  // *why is left at Reject::kCount (a sample that is simply not for this reader).
  using Keep = std::function<bool(const T&, Reject* why)>;

  ReaderPump(Reader<T>* source, const std::string& topic, size_t max_queued, Keep keep = {})
      : source_(source),
        prefix_(RejectPrefix(topic)),
        max_queued_(max_queued < 1 ? 1 : max_queued),
        keep_(std::move(keep)) {
    source_->SetNotify([this] {
      {
        std::lock_guard<std::mutex> lock(mu_);
        poked_ = true;
      }
      cv_.notify_one();
    });
    thread_ = std::thread([this] { Loop(); });
  }

  ~ReaderPump() override {
    source_->SetNotify({});  // the source outlives the pump
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }

  ReaderPump(const ReaderPump&) = delete;
  ReaderPump& operator=(const ReaderPump&) = delete;

  std::optional<Result<Received<T>>> TryTake() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (queue_.empty()) return std::nullopt;
    Received<T> r = std::move(queue_.front());
    queue_.pop_front();
    return Result<Received<T>>(std::move(r));
  }

  // Like a transport reader's: once SetNotify({}) returns, no callback runs or will run.
  void SetNotify(std::function<void()> notify) override {
    std::lock_guard<std::mutex> lock(notify_mu_);
    notify_ = std::move(notify);
  }

  int matched() const override { return source_->matched(); }

  void AppendRejected(std::vector<std::pair<std::string, double>>* out) const override {
    source_->AppendRejected(out);
    rejects_.AppendTo(prefix_, out);
  }

  // Samples waiting to be taken.
  size_t queued() const {
    std::lock_guard<std::mutex> lock(mu_);
    return queue_.size();
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mu_);
    while (!stop_) {
      lock.unlock();
      bool moved = false;
      while (auto r = source_->TryTake()) {
        if (!r->ok()) continue;
        Received<T> got = std::move(*r).value();
        if (!got.disposed && keep_) {
          Reject why = Reject::kCount;
          if (!keep_(got.value, &why)) {
            if (why != Reject::kCount) rejects_.Add(why);
            continue;
          }
        }
        std::lock_guard<std::mutex> q(mu_);
        if (queue_.size() >= max_queued_) {
          queue_.pop_front();
          rejects_.Add(Reject::kResourceLimit);
        }
        queue_.push_back(std::move(got));
        moved = true;
      }
      if (moved) {
        std::lock_guard<std::mutex> n(notify_mu_);
        if (notify_) notify_();
      }
      lock.lock();
      // The poll bounds what a missed wake-up could delay (a transport may coalesce them).
      cv_.wait_for(lock, std::chrono::milliseconds(100), [&] { return stop_ || poked_; });
      poked_ = false;
    }
  }

  Reader<T>* source_;
  const std::string prefix_;
  const size_t max_queued_;
  const Keep keep_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Received<T>> queue_;
  bool poked_ = false, stop_ = false;
  std::mutex notify_mu_;
  std::function<void()> notify_;
  RejectCounts rejects_;
  std::thread thread_;
};

}  // namespace atena
