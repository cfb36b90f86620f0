// ReaderPump (common/service/reader_pump.h): what it keeps, counts, drops and tells its owner.
#include "common/service/reader_pump.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <deque>
#include <map>
#include <thread>

#include "common/service/local_channel.h"
#include "common/service/messages.h"

namespace atena {
namespace {

// A transport reader that can also hand out refusals (error results), as a DDS reader does.
class FakeReader final : public Reader<AckMsg> {
 public:
  void Push(Result<Received<AckMsg>> r) {
    std::function<void()> n;
    {
      std::lock_guard<std::mutex> lock(mu_);
      q_.push_back(std::move(r));
      n = notify_;
    }
    if (n) n();
  }
  std::optional<Result<Received<AckMsg>>> TryTake() override {
    std::lock_guard<std::mutex> lock(mu_);
    if (q_.empty()) return std::nullopt;
    auto r = std::move(q_.front());
    q_.pop_front();
    return r;
  }
  void SetNotify(std::function<void()> n) override {
    std::lock_guard<std::mutex> lock(mu_);
    notify_ = std::move(n);
  }
  bool has_notify() {
    std::lock_guard<std::mutex> lock(mu_);
    return static_cast<bool>(notify_);
  }
  int matched() const override { return 3; }
  void AppendRejected(std::vector<std::pair<std::string, double>>* out) const override {
    AddRejectCounter(out, "rejected/ack/undecodable", 1);
  }

 private:
  std::mutex mu_;
  std::deque<Result<Received<AckMsg>>> q_;
  std::function<void()> notify_;
};

AckMsg Ack(const std::string& agent, uint64_t uid) {
  AckMsg a;
  a.agent_id = agent;
  a.episode_uid = uid;
  return a;
}

template <typename Pred>
bool WaitUntil(Pred p, double seconds = 5) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!p()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

std::map<std::string, double> Counters(const Reader<AckMsg>& r) {
  std::vector<std::pair<std::string, double>> v;
  r.AppendRejected(&v);
  return {v.begin(), v.end()};
}

TEST(ReaderPump, KeepsWhatItsFilterKeepsAndCountsWhatItRefuses) {
  FakeReader source;
  ReaderPump<AckMsg> pump(&source, "atena/ack", 16, [](const AckMsg& a, Reject* why) {
    if (a.agent_id == "other") return false;  // not for this reader: not counted
    if (a.episode_uid >= 100) {
      *why = Reject::kUnknownId;
      return false;
    }
    return true;
  });
  EXPECT_EQ(pump.matched(), 3);
  source.Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 1), false, {}}));
  source.Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("other", 2), false, {}}));
  source.Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 100), false, {}}));
  source.Push(Result<Received<AckMsg>>(Status::Error("refused by the transport")));  // counted there
  source.Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 3), false, {}}));
  // A disposal notice passes whatever its (empty) value says.
  source.Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("", 0), true, {}}));
  ASSERT_TRUE(WaitUntil([&] { return pump.queued() == 3; }));
  std::vector<uint64_t> got;
  std::vector<bool> disposed;
  while (auto r = pump.TryTake()) {
    ASSERT_TRUE(r->ok());
    got.push_back(r->value().value.episode_uid);
    disposed.push_back(r->value().disposed);
  }
  EXPECT_EQ(got, (std::vector<uint64_t>{1, 3, 0}));
  EXPECT_EQ(disposed, (std::vector<bool>{false, false, true}));
  const auto c = Counters(pump);
  EXPECT_EQ(c.at("rejected/ack/unknown_id"), 1);
  EXPECT_EQ(c.at("rejected/ack/undecodable"), 1);  // the source's own, passed through
  EXPECT_EQ(c.count("rejected/ack/resource_limit"), 0u);
}

TEST(ReaderPump, AFullQueueDropsTheOldestAndCountsIt) {
  LocalTopic<AckMsg> topic;
  Reader<AckMsg>* source = topic.NewReader();
  Writer<AckMsg>* w = topic.NewWriter();
  ReaderPump<AckMsg> pump(source, "atena/ack", 3);
  for (uint64_t i = 1; i <= 5; ++i) ASSERT_TRUE(w->Write(Ack("me", i)).ok());
  ASSERT_TRUE(WaitUntil([&] {
    const auto c = Counters(pump);
    return c.count("rejected/ack/resource_limit") && c.at("rejected/ack/resource_limit") == 2;
  }));
  std::vector<uint64_t> got;
  while (auto r = pump.TryTake()) got.push_back(r->value().value.episode_uid);
  EXPECT_EQ(got, (std::vector<uint64_t>{3, 4, 5}));  // the newest, in order
}

TEST(ReaderPump, TellsItsOwnerAndStopsTellingOnceCleared) {
  auto source = std::make_unique<FakeReader>();
  std::atomic<int> told{0};
  {
    ReaderPump<AckMsg> pump(source.get(), "atena/ack", 8);
    EXPECT_TRUE(source->has_notify());
    pump.SetNotify([&] { ++told; });
    source->Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 1), false, {}}));
    ASSERT_TRUE(WaitUntil([&] { return told.load() >= 1; }));
    pump.SetNotify({});
    const int before = told.load();
    source->Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 2), false, {}}));
    ASSERT_TRUE(WaitUntil([&] { return pump.queued() == 2; }));
    EXPECT_EQ(told.load(), before);
  }
  // Gone: the source (which outlives it) no longer calls into it.
  EXPECT_FALSE(source->has_notify());
  source->Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 3), false, {}}));
}

// Without a wake-up from its source (a transport may coalesce them), the pump still moves what
// arrived within its poll.
TEST(ReaderPump, PollsWhenNoWakeUpComes) {
  FakeReader source;
  ReaderPump<AckMsg> pump(&source, "atena/ack", 8);
  source.SetNotify({});  // the source forgets the pump's wake-up
  source.Push(Result<Received<AckMsg>>(Received<AckMsg>{Ack("me", 7), false, {}}));
  ASSERT_TRUE(WaitUntil([&] { return pump.queued() == 1; }, 2));
}

}  // namespace
}  // namespace atena
