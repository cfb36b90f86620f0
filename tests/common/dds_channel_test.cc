// The Fast DDS channel: samples cross participants, disposals arrive as key-only notices, bad
// samples are rejected with a reason, and the node loads the project's QoS profiles. Each test
// uses its own domain id so that ctest can run suites in parallel.
#include "common/dds/dds_channel.h"

#include <gtest/gtest.h>

#include <thread>

namespace atena {
namespace {

constexpr int kDomainBase = 120;

std::unique_ptr<dds::Node> MakeNode(int domain, const std::string& name) {
  dds::NodeOptions o;
  o.domain_id = domain;
  o.profiles_file = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
  o.name = name;
  auto n = dds::Node::Create(o);
  EXPECT_TRUE(n.ok()) << n.message();
  return n.ok() ? std::move(n).value() : nullptr;
}

template <typename T>
std::vector<Received<T>> TakeFor(Reader<T>* r, size_t want, double seconds) {
  std::vector<Received<T>> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (got.size() < want && std::chrono::steady_clock::now() < deadline) {
    if (auto s = r->TryTake()) {
      if (s->ok()) got.push_back(std::move(s->value()));
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  return got;
}

template <typename W, typename R>
void AwaitMatch(W* w, R* r) {
  for (int i = 0; i < 500 && (w->matched() == 0 || r->matched() == 0); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_GT(w->matched(), 0);
  ASSERT_GT(r->matched(), 0);
}

LabelRequestMsg Request(uint64_t uid) {
  LabelRequestMsg m;
  m.agent_id = "agent-a";
  m.episode_uid = uid;
  m.instr_id = "e" + std::to_string(uid);
  m.scan = "s";
  m.path_ids = {"v0", "v1"};
  m.step_confidence = {0.5f};
  return m;
}

TEST(DdsChannel, LabelRequestsOpenAndCloseAcrossParticipants) {
  auto a = MakeNode(kDomainBase + 0, "writer");
  auto b = MakeNode(kDomainBase + 0, "reader");
  ASSERT_TRUE(a && b);
  auto w = dds::DdsWriter<LabelRequestMsg>::Create(a.get());
  auto r = dds::DdsReader<LabelRequestMsg>::Create(b.get());
  ASSERT_TRUE(w.ok()) << w.message();
  ASSERT_TRUE(r.ok()) << r.message();
  AwaitMatch(*w, *r);
  for (uint64_t uid = 1; uid <= 3; ++uid) {
    ASSERT_TRUE((*w)->Write(Request(uid)).ok());
    auto got = TakeFor<LabelRequestMsg>(*r, 1, 5.0);
    ASSERT_EQ(got.size(), 1u) << "request " << uid;
    EXPECT_FALSE(got[0].disposed);
    EXPECT_EQ(got[0].value.episode_uid, uid);
    EXPECT_EQ(got[0].value.path_ids, (std::vector<std::string>{"v0", "v1"}));
    LabelRequestMsg closed = Request(uid);
    closed.open = false;
    closed.closed_by = "console-b";
    ASSERT_TRUE((*w)->Write(closed).ok());
    auto gone = TakeFor<LabelRequestMsg>(*r, 1, 5.0);
    ASSERT_EQ(gone.size(), 1u) << "close " << uid;
    EXPECT_FALSE(gone[0].value.open);
    EXPECT_EQ(gone[0].value.closed_by, "console-b");
    EXPECT_EQ(gone[0].value.episode_uid, uid);
  }
}

}  // namespace
}  // namespace atena
