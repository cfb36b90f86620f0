// The in-process implementation of the channel seam: a topic fans each written sample out to
// every reader's queue. Reliable and unbounded (nothing dropped); no durability (a reader sees
// only what is written after it was created). Used by tests and in-process runs of the roles.
#pragma once

#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "common/service/channel.h"

namespace atena {

template <typename T>
class LocalTopic {
 public:
  class LocalReader final : public Reader<T> {
   public:
    std::optional<Result<Received<T>>> TryTake() override {
      std::lock_guard<std::mutex> lock(mu_);
      if (q_.empty()) return std::nullopt;
      Received<T> r = std::move(q_.front());
      q_.pop_front();
      return Result<Received<T>>(std::move(r));
    }
    void SetNotify(std::function<void()> n) override {
      std::lock_guard<std::mutex> lock(mu_);
      notify_ = std::move(n);
    }
    int matched() const override { return 1; }
    void Push(Received<T> r) {
      std::lock_guard<std::mutex> lock(mu_);
      q_.push_back(std::move(r));
      if (notify_) notify_();  // under the lock: SetNotify({}) is a barrier
    }

   private:
    std::mutex mu_;
    std::deque<Received<T>> q_;
    std::function<void()> notify_;
  };

  class LocalWriter final : public Writer<T> {
   public:
    explicit LocalWriter(LocalTopic* t) : topic_(t) {}
    Status Write(const T& s) override {
      topic_->Fan(Received<T>{s, false, {}});
      return Status::Ok();
    }
    int matched() const override { return topic_->readers(); }
    Status Flush(double) override { return Status::Ok(); }  // delivery is synchronous

   private:
    LocalTopic* topic_;
  };

  Reader<T>* NewReader() {
    std::lock_guard<std::mutex> lock(mu_);
    readers_.push_back(std::make_unique<LocalReader>());
    return readers_.back().get();
  }
  Writer<T>* NewWriter() {
    std::lock_guard<std::mutex> lock(mu_);
    writers_.push_back(std::make_unique<LocalWriter>(this));
    return writers_.back().get();
  }
  // Delivers `r` as a transport would, to every reader (tests: a sample the DDS reader refused,
  // which a local writer cannot produce).
  void Inject(Received<T> r) { Fan(r); }
  int readers() const {
    std::lock_guard<std::mutex> lock(mu_);
    return static_cast<int>(readers_.size());
  }

 private:
  void Fan(const Received<T>& r) {
    std::vector<LocalReader*> rs;
    {
      std::lock_guard<std::mutex> lock(mu_);
      for (auto& x : readers_) rs.push_back(x.get());
    }
    for (auto* x : rs) x->Push(r);
  }
  mutable std::mutex mu_;
  std::vector<std::unique_ptr<LocalReader>> readers_;
  std::vector<std::unique_ptr<LocalWriter>> writers_;
};

}  // namespace atena
