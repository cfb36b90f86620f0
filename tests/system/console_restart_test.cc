// The labelers as processes over Fast DDS against a learner written here (FakeLearner on DDS
// endpoints), with kill -9:
//   - atena-oracle answers while every LabelAck is lost, is killed with SIGKILL, and restarted on
//     its journal: the labels it had sent but never had confirmed are sent again, the learner
//     confirms them (as duplicates: it had applied them), nothing is applied twice;
//   - atena-oracle journals into its state directory when no --journal is given;
//   - atena-console --scripted uses --journal and --grace.
// Each test runs on its own DDS domain.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/dataset.h"
#include "oracle_console/journal.h"
#include "tests/oracle_console/label_fakes.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using console::JournalEntry;
using testing::Process;
using Key = std::pair<std::string, uint64_t>;

// The learner's endpoints in this process.
struct DdsLearner {
  std::unique_ptr<dds::Node> node;
  std::unique_ptr<testing::FakeLearner> learner;
  dds::DdsWriter<LabelRequestMsg>* requests = nullptr;
  dds::DdsReader<LabelMsg>* labels = nullptr;
  dds::DdsWriter<LabelAckMsg>* acks = nullptr;

  static std::unique_ptr<DdsLearner> Create(int domain) {
    auto l = std::make_unique<DdsLearner>();
    dds::NodeOptions o;
    o.domain_id = domain;
    o.name = "fake learner";
    auto node = dds::Node::Create(o);
    EXPECT_TRUE(node.ok()) << node.message();
    if (!node.ok()) return nullptr;
    l->node = std::move(node).value();
    auto rw = dds::DdsWriter<LabelRequestMsg>::Create(l->node.get());
    auto lr = dds::DdsReader<LabelMsg>::Create(l->node.get());
    auto aw = dds::DdsWriter<LabelAckMsg>::Create(l->node.get());
    for (const Status& s : {rw.status(), lr.status(), aw.status()}) {
      EXPECT_TRUE(s.ok()) << s.message();
      if (!s.ok()) return nullptr;
    }
    l->requests = *rw;
    l->labels = *lr;
    l->acks = *aw;
    l->learner = std::make_unique<testing::FakeLearner>(l->requests, l->labels, l->acks, "fake-learner");
    return l;
  }
  // Until the labeler process has matched all three topics.
  bool WaitMatched(double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      if (requests->matched() > 0 && labels->matched() > 0 && acks->matched() > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }
  // Pumps the learner until `done` or the time is up.
  bool PumpUntil(const std::function<bool()>& done, double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      learner->Pump();
      if (done()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
};

class ConsoleRestartTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeWorldAndCheckpoint(dir_->file("world"), dir_->file("policy.ckpt"));
    auto ds = LoadDataset(WorldSpec(dir_->file("world"), Task::kR2R, {"val_unseen"}));
    ASSERT_TRUE(ds.ok()) << ds.message();
    episodes_ = new std::vector<Episode>(ds->split("val_unseen")->episodes);
  }
  static void TearDownTestSuite() {
    delete episodes_;
    delete dir_;
  }
  static std::string File(const std::string& name) { return dir_->file(name); }
  static std::vector<std::string> Env(int domain, const std::string& state) {
    return {"ATENA_DOMAIN_ID=" + std::to_string(domain), "ATENA_STATE_DIR=" + state};
  }
  // A request for the i-th episode (answerable from ground truth), episode uid 1000 + i.
  static LabelRequestMsg Request(size_t i) {
    const Episode& e = (*episodes_)[i % episodes_->size()];
    LabelRequestMsg r;
    r.agent_id = "agent-r";
    r.episode_uid = 1000 + i;
    r.instr_id = e.instr_id;
    r.scan = e.scan;
    r.instruction = e.instruction;
    r.path_ids = e.path;
    return r;
  }
  static std::map<JournalEntry::Kind, int> Kinds(const std::string& journal) {
    std::map<JournalEntry::Kind, int> n;
    auto c = console::ReadJournal(journal);
    EXPECT_TRUE(c.ok()) << c.message();
    if (c.ok())
      for (const JournalEntry& e : c->entries) ++n[e.kind];
    return n;
  }

  static testing::TempDir* dir_;
  static std::vector<Episode>* episodes_;
};
testing::TempDir* ConsoleRestartTest::dir_ = nullptr;
std::vector<Episode>* ConsoleRestartTest::episodes_ = nullptr;

TEST_F(ConsoleRestartTest, AKilledOracleResendsWhatTheLearnerNeverConfirmed) {
  constexpr int kDomain = 171;
  constexpr size_t kFirst = 6, kSecond = 4;
  const std::string journal = File("oracle-k.journal"), state = File("state-k");
  auto l = DdsLearner::Create(kDomain);
  ASSERT_NE(l, nullptr);
  testing::FakeLearner& learner = *l->learner;
  const std::vector<std::string> args{"--world",   File("world"), "--id",        "oracle-k",
                                      "--journal", journal,       "--log-level", "warn"};

  // First life: every answer reaches the learner, none of its acknowledgements come back.
  learner.drop_acks = 1 << 30;
  Process first;
  ASSERT_TRUE(first.Start("atena-oracle", args, File("oracle-k1.log"), Env(kDomain, state)));
  ASSERT_TRUE(l->WaitMatched(30)) << first.Output();
  for (size_t i = 0; i < kFirst; ++i) learner.Open(Request(i));
  ASSERT_TRUE(l->PumpUntil([&] { return learner.applied.size() == kFirst; }, 30)) << first.Output();
  // Resent while unconfirmed (every 2 s): wait for one resend, then kill -9.
  ASSERT_TRUE(l->PumpUntil([&] { return learner.labels_received > static_cast<long>(kFirst); }, 10));
  first.Signal(SIGKILL);
  EXPECT_EQ(first.Wait(10), 128 + SIGKILL);
  auto kinds = Kinds(journal);
  EXPECT_EQ(kinds[JournalEntry::Kind::kSent], static_cast<int>(kFirst));
  EXPECT_EQ(kinds[JournalEntry::Kind::kConfirmed], 0);

  // Second life: acknowledgements flow; new requests arrive on the freed (reused) slots.
  learner.drop_acks = 0;
  const long acks_before = learner.acks_sent;
  for (size_t i = kFirst; i < kFirst + kSecond; ++i) learner.Open(Request(i));
  Process second;
  ASSERT_TRUE(second.Start("atena-oracle", args, File("oracle-k2.log"), Env(kDomain, state)));
  ASSERT_TRUE(l->PumpUntil(
      [&] {
        return learner.applied.size() == kFirst + kSecond &&
               Kinds(journal)[JournalEntry::Kind::kConfirmed] == static_cast<int>(kFirst + kSecond);
      },
      60))
      << second.Output();
  EXPECT_EQ(second.Stop(), 0) << second.Output();
  for (const auto& [k, n] : learner.applied_count) EXPECT_EQ(n, 1) << k.first << "/" << k.second;
  EXPECT_GE(learner.acks_sent - acks_before, static_cast<long>(kFirst + kSecond));

  auto summary = ReadJsonFile(state + "/atena-oracle-oracle-k.summary.json");
  ASSERT_TRUE(summary.ok()) << summary.message();
  const nlohmann::json& s = *summary;
  EXPECT_EQ(s["answered"], kSecond) << s.dump();            // the first ones were answered before
  EXPECT_EQ(s["confirmed"], kFirst + kSecond) << s.dump();  // ... and confirmed only now
  EXPECT_EQ(s["ack_duplicate"], kFirst) << s.dump();        // (the learner had applied them)
  EXPECT_GE(s["resent"].get<long>(), static_cast<long>(kFirst)) << s.dump();
  kinds = Kinds(journal);
  EXPECT_EQ(kinds[JournalEntry::Kind::kDecided], static_cast<int>(kFirst + kSecond));
  EXPECT_EQ(kinds[JournalEntry::Kind::kConfirmed], static_cast<int>(kFirst + kSecond));
}

TEST_F(ConsoleRestartTest, TheOracleJournalsIntoItsStateDirectoryByDefault) {
  constexpr int kDomain = 172;
  const std::string state = File("state-d");
  auto l = DdsLearner::Create(kDomain);
  ASSERT_NE(l, nullptr);
  Process oracle;
  ASSERT_TRUE(oracle.Start("atena-oracle",
                           {"--world", File("world"), "--id", "oracle-d", "--log-level", "warn"},
                           File("oracle-d.log"), Env(kDomain, state)));
  ASSERT_TRUE(l->WaitMatched(30)) << oracle.Output();
  l->learner->Open(Request(0));
  const std::string journal = state + "/atena-oracle-oracle-d.journal";
  ASSERT_TRUE(l->PumpUntil([&] { return l->learner->applied.size() == 1; }, 30)) << oracle.Output();
  ASSERT_TRUE(l->PumpUntil([&] { return Kinds(journal)[JournalEntry::Kind::kConfirmed] == 1; }, 10));
  EXPECT_EQ(oracle.Stop(), 0) << oracle.Output();
  auto kinds = Kinds(journal);
  EXPECT_EQ(kinds[JournalEntry::Kind::kDecided], 1);
  EXPECT_EQ(kinds[JournalEntry::Kind::kConfirmed], 1);
}

TEST_F(ConsoleRestartTest, TheScriptedConsoleUsesItsJournalAndGrace) {
  constexpr int kDomain = 173;
  const std::string journal = File("console-s.journal");
  auto l = DdsLearner::Create(kDomain);
  ASSERT_NE(l, nullptr);
  Process console;
  ASSERT_TRUE(console.Start("atena-console",
                            {"--scripted", "--world", File("world"), "--id", "console-s", "--journal",
                             journal, "--grace", "1.5", "--log-level", "warn"},
                            File("console-s.log"), Env(kDomain, File("state-s"))));
  ASSERT_TRUE(l->WaitMatched(30)) << console.Output();
  const auto opened = std::chrono::steady_clock::now();
  l->learner->Open(Request(0));
  ASSERT_TRUE(l->PumpUntil([&] { return l->learner->applied.size() == 1; }, 30)) << console.Output();
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - opened).count();
  EXPECT_GE(waited, 1.4) << "the label did not wait out --grace 1.5";
  ASSERT_TRUE(l->PumpUntil([&] { return Kinds(journal)[JournalEntry::Kind::kConfirmed] == 1; }, 10));
  EXPECT_EQ(console.Stop(), 0) << console.Output();
  auto kinds = Kinds(journal);
  EXPECT_EQ(kinds[JournalEntry::Kind::kDecided], 1);
  EXPECT_EQ(kinds[JournalEntry::Kind::kSent], 1);
}

}  // namespace
}  // namespace atena
