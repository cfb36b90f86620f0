#include "oracle_console/label_desk.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "common/core/hash.h"
#include "oracle_console/journal.h"
#include "tests/oracle_console/journal_formats.h"
#include "tests/oracle_console/label_fakes.h"
#include "tests/support/test_util.h"

namespace atena::console {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

// Each episode its own slot (slots are reused only where a test says so).
uint32_t SlotOf(const std::string& agent, uint64_t uid) {
  return static_cast<uint32_t>(std::hash<std::string>{}(agent) % 1000 * 100000 + uid % 100000);
}

LabelRequestMsg Request(const std::string& agent, uint64_t uid, const std::string& instr = "") {
  LabelRequestMsg r;
  r.slot = SlotOf(agent, uid);
  r.agent_id = agent;
  r.episode_uid = uid;
  r.open = true;
  r.learner_id = "learner";
  r.instr_id = instr.empty() ? agent + "_" + std::to_string(uid) : instr;
  r.instruction = "walk to the kitchen";
  return r;
}

LabelRequestMsg Closed(const std::string& agent, uint64_t uid, const std::string& by) {
  LabelRequestMsg r = Request(agent, uid);
  r.open = false;
  r.closed_by = by;
  return r;
}

// Epoch 0: that of Request's learner.
LabelAckMsg Ack(const std::string& labeler, const std::string& agent, uint64_t uid,
                LabelOutcome outcome = LabelOutcome::kApplied, uint64_t epoch = 0) {
  return testing::LabelAckTo(labeler, agent, uid, outcome, epoch);
}

DeskOptions Options(const std::string& labeler = "console", double grace_s = 5.0,
                    const std::string& journal = "") {
  DeskOptions o;
  o.labeler_id = labeler;
  o.grace_s = grace_s;
  o.journal_path = journal;
  return o;
}

std::unique_ptr<LabelDesk> MustOpen(const DeskOptions& o, Clock::time_point now) {
  auto d = LabelDesk::Open(o, now);
  EXPECT_TRUE(d.ok()) << d.message();
  return d.ok() ? std::move(d).value() : nullptr;
}

std::vector<Key> QueueKeys(const LabelDesk& d) {
  std::vector<Key> out;
  for (const QueuedRequest* q : d.Queue()) out.emplace_back(q->request.agent_id, q->request.episode_uid);
  return out;
}

std::vector<Key> DueKeys(const LabelDesk& d, Clock::time_point now) {
  std::vector<Key> out;
  for (const LabelMsg& m : d.Due(now)) out.emplace_back(m.agent_id, m.episode_uid);
  return out;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

uint64_t GoodBytes(const std::string& path) {
  auto c = ReadJournal(path);
  EXPECT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->damage, "");
  return c->good_bytes;
}

std::string AllWarnings(const LabelDesk& d) {
  std::string s;
  for (const auto& w : d.warnings()) s += w + "\n";
  return s;
}

TEST(LabelDesk, ValidatesOptions) {
  EXPECT_TRUE(ValidateDeskOptions(Options()).ok());
  EXPECT_TRUE(ValidateDeskOptions(Options("x", 0.0)).ok());
  EXPECT_TRUE(ValidateDeskOptions(Options("x", 3600.0)).ok());
  EXPECT_FALSE(ValidateDeskOptions(Options("")).ok());
  EXPECT_FALSE(ValidateDeskOptions(Options("x", -0.5)).ok());
  EXPECT_FALSE(ValidateDeskOptions(Options("x", 3600.5)).ok());
  EXPECT_FALSE(ValidateDeskOptions(Options("x", std::nan(""))).ok());
  EXPECT_FALSE(ValidateDeskOptions(Options("x", std::numeric_limits<double>::infinity())).ok());
  DeskOptions o = Options();
  o.history = 0;
  EXPECT_FALSE(ValidateDeskOptions(o).ok());
  EXPECT_FALSE(LabelDesk::Open(o, Clock::now()).ok());
}

TEST(LabelDesk, QueueIsOldestFirstAndSkipMovesBehind) {
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options(), t0);
  ASSERT_NE(desk, nullptr);
  desk->OnRequest(Request("b", 2), t0 + seconds(2));
  desk->OnRequest(Request("a", 1), t0 + seconds(1));
  desk->OnRequest(Request("c", 3), t0 + seconds(3));
  desk->OnRequest(Request("a", 0), t0 + seconds(3));  // same time as c: ties by key
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"a", 1}, {"b", 2}, {"a", 0}, {"c", 3}}));

  // A re-delivery keeps its place (and its received time).
  desk->OnRequest(Request("a", 1), t0 + seconds(9));
  EXPECT_EQ(desk->Find({"a", 1})->received, t0 + seconds(1));
  EXPECT_EQ(desk->Queue().size(), 4u);

  ASSERT_TRUE(desk->Skip({"a", 1}).ok());
  EXPECT_TRUE(desk->Find({"a", 1})->skipped);
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"b", 2}, {"a", 0}, {"c", 3}, {"a", 1}}));
  ASSERT_TRUE(desk->Skip({"b", 2}).ok());
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"a", 0}, {"c", 3}, {"a", 1}, {"b", 2}}));
  // Skipping a skipped one again moves it behind the other skipped ones.
  ASSERT_TRUE(desk->Skip({"a", 1}).ok());
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"a", 0}, {"c", 3}, {"b", 2}, {"a", 1}}));
  EXPECT_FALSE(desk->Skip({"zz", 9}).ok());
  EXPECT_EQ(desk->Find({"zz", 9}), nullptr);
}

TEST(LabelDesk, ClosedRequestsLeaveAndStayGone) {
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options(), t0);
  ASSERT_NE(desk, nullptr);
  desk->OnRequest(Request("a", 1), t0);
  desk->OnRequest(Request("b", 2), t0 + seconds(1));
  desk->OnRequest(Closed("a", 1, "console-2"), t0 + seconds(2));
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"b", 2}}));
  EXPECT_EQ(desk->Find({"a", 1}), nullptr);
  // A late re-delivery of the open sample does not bring it back.
  desk->OnRequest(Request("a", 1), t0 + seconds(3));
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"b", 2}}));
  EXPECT_FALSE(desk->Decide({"a", 1}, true, t0 + seconds(3)).ok());
  // Closing something never seen is remembered too.
  desk->OnRequest(Closed("c", 3, "timeout"), t0 + seconds(4));
  desk->OnRequest(Request("c", 3), t0 + seconds(5));
  EXPECT_EQ(desk->Find({"c", 3}), nullptr);
}

TEST(LabelDesk, OutboxWaitsOutTheGracePeriod) {
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options("console", 5.0), t0);
  ASSERT_NE(desk, nullptr);
  desk->OnRequest(Request("a", 1), t0);
  desk->OnRequest(Request("b", 2), t0);
  EXPECT_FALSE(desk->Decide({"x", 9}, true, t0).ok());
  ASSERT_TRUE(desk->Decide({"a", 1}, true, t0).ok());
  ASSERT_TRUE(desk->Decide({"b", 2}, false, t0 + seconds(1)).ok());
  EXPECT_FALSE(desk->Decide({"a", 1}, false, t0 + seconds(1)).ok());  // already decided
  EXPECT_TRUE(desk->Queue().empty());
  EXPECT_EQ(desk->pending(), 2u);

  EXPECT_TRUE(desk->Due(t0).empty());
  EXPECT_TRUE(desk->Due(t0 + milliseconds(4999)).empty());
  EXPECT_EQ(DueKeys(*desk, t0 + seconds(5)), (std::vector<Key>{{"a", 1}}));
  const auto due = desk->Due(t0 + seconds(6));
  ASSERT_EQ(due.size(), 2u);
  EXPECT_EQ(due[0].agent_id, "a");
  EXPECT_TRUE(due[0].success);
  EXPECT_EQ(due[0].labeler_id, "console");
  EXPECT_EQ(due[1].agent_id, "b");
  EXPECT_FALSE(due[1].success);

  ASSERT_TRUE(desk->MarkSent({"a", 1}, t0 + seconds(6)).ok());
  EXPECT_FALSE(desk->MarkSent({"a", 1}, t0 + seconds(6)).ok());  // not pending any more
  EXPECT_FALSE(desk->MarkSent({"x", 9}, t0 + seconds(6)).ok());
  EXPECT_EQ(DueKeys(*desk, t0 + seconds(6)), (std::vector<Key>{{"b", 2}}));
  EXPECT_EQ(desk->labeled(), 0);  // sent, not confirmed
  EXPECT_EQ(desk->unconfirmed(), 1u);
  EXPECT_EQ(desk->pending(), 1u);

  const auto recent = desk->Recent();
  ASSERT_EQ(recent.size(), 2u);
  EXPECT_EQ(recent[0]->key, Key("b", 2));  // newest first
  EXPECT_EQ(recent[0]->state, EntryState::kPending);
  EXPECT_EQ(recent[1]->state, EntryState::kSent);
  EXPECT_STREQ(EntryStateName(recent[1]->state), "sent");
  EXPECT_EQ(EntryText(*recent[1]), "sent, waiting for learner");

  // A sent (or pending) request re-delivered open is not queued again.
  desk->OnRequest(Request("a", 1), t0 + seconds(7));
  desk->OnRequest(Request("b", 2), t0 + seconds(7));
  EXPECT_TRUE(desk->Queue().empty());
}

TEST(LabelDesk, ZeroGraceIsDueAtOnce) {
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options("console", 0.0), t0);
  ASSERT_NE(desk, nullptr);
  desk->OnRequest(Request("a", 1), t0);
  ASSERT_TRUE(desk->Decide({"a", 1}, true, t0).ok());
  EXPECT_EQ(DueKeys(*desk, t0), (std::vector<Key>{{"a", 1}}));
}

TEST(LabelDesk, UndoTakesBackTheNewestPendingDecision) {
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options("console", 5.0), t0);
  ASSERT_NE(desk, nullptr);
  EXPECT_FALSE(desk->Undo(t0).ok());  // nothing pending
  desk->OnRequest(Request("a", 1), t0);
  desk->OnRequest(Request("b", 2), t0 + seconds(1));
  desk->OnRequest(Request("c", 3), t0 + seconds(2));
  ASSERT_TRUE(desk->Decide({"a", 1}, true, t0 + seconds(3)).ok());
  ASSERT_TRUE(desk->Decide({"b", 2}, false, t0 + seconds(4)).ok());
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"c", 3}}));

  auto undone = desk->Undo(t0 + seconds(5));
  ASSERT_TRUE(undone.ok()) << undone.message();
  EXPECT_EQ(*undone, Key("b", 2));
  // Back in the queue at its original place (received before c).
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"b", 2}, {"c", 3}}));
  EXPECT_EQ(desk->Find({"b", 2})->received, t0 + seconds(1));
  EXPECT_EQ(desk->Find({"b", 2})->request.instruction, "walk to the kitchen");
  EXPECT_EQ(desk->pending(), 1u);
  EXPECT_EQ(desk->Recent()[0]->state, EntryState::kUndone);
  EXPECT_EQ(DueKeys(*desk, t0 + seconds(60)), (std::vector<Key>{{"a", 1}}));

  // It can be decided again, differently.
  ASSERT_TRUE(desk->Decide({"b", 2}, true, t0 + seconds(6)).ok());
  const auto due = desk->Due(t0 + seconds(60));
  ASSERT_EQ(due.size(), 2u);
  EXPECT_TRUE(due[1].success);

  // Sent decisions cannot be taken back: undo reaches only the pending ones, then errs.
  ASSERT_TRUE(desk->MarkSent({"a", 1}, t0 + seconds(60)).ok());
  ASSERT_TRUE(desk->MarkSent({"b", 2}, t0 + seconds(60)).ok());
  auto none = desk->Undo(t0 + seconds(61));
  EXPECT_FALSE(none.ok());
  EXPECT_NE(none.message().find("pending"), std::string::npos) << none.message();
  EXPECT_EQ(desk->unconfirmed(), 2u);
  EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"c", 3}}));
}

TEST(LabelDesk, TwoDesksNeverLabelTheSameEpisodeTwice) {
  const Clock::time_point t0 = Clock::now();
  auto a = MustOpen(Options("A", 5.0), t0);
  auto b = MustOpen(Options("B", 5.0), t0);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  for (LabelDesk* d : {a.get(), b.get()}) {
    d->OnRequest(Request("agent", 1), t0);
    d->OnRequest(Request("agent", 2), t0);
  }
  // Episode 1: A decides and sends; B has not touched it.
  ASSERT_TRUE(a->Decide({"agent", 1}, true, t0).ok());
  // Episode 2: both decide; A's grace runs out first.
  ASSERT_TRUE(a->Decide({"agent", 2}, true, t0 + seconds(1)).ok());
  ASSERT_TRUE(b->Decide({"agent", 2}, false, t0 + seconds(2)).ok());
  for (const LabelMsg& m : a->Due(t0 + seconds(6)))
    ASSERT_TRUE(a->MarkSent({m.agent_id, m.episode_uid}, t0 + seconds(6)).ok());
  EXPECT_EQ(a->unconfirmed(), 2u);

  // The learner closes both with closed_by = A; the notices reach both desks.
  for (uint64_t uid : {1, 2}) {
    b->OnRequest(Closed("agent", uid, "A"), t0 + seconds(6));
    a->OnRequest(Closed("agent", uid, "A"), t0 + seconds(6));
  }
  EXPECT_TRUE(b->Queue().empty());
  EXPECT_EQ(b->pending(), 0u);
  EXPECT_TRUE(b->Due(t0 + seconds(60)).empty());
  ASSERT_EQ(b->Recent().size(), 1u);
  EXPECT_EQ(b->Recent()[0]->state, EntryState::kCancelled);
  EXPECT_EQ(b->Recent()[0]->note, "taken by A");
  EXPECT_FALSE(b->MarkSent({"agent", 2}, t0 + seconds(60)).ok());
  EXPECT_FALSE(b->Undo(t0 + seconds(60)).ok());  // a cancelled one is not pending
  // A's own sent entries are untouched by its own closing notices.
  EXPECT_EQ(a->Recent()[0]->state, EntryState::kSent);
  EXPECT_EQ(a->Recent()[1]->state, EntryState::kSent);
  // Re-deliveries of the open samples do not come back to B.
  b->OnRequest(Request("agent", 2), t0 + seconds(61));
  EXPECT_TRUE(b->Queue().empty());
}

TEST(LabelDesk, OwnClosingNoticeDoesNotCancelPendingDecision) {
  // closed_by == our labeler id: the learner heard from this labeler (e.g. before a crash);
  // the pending decision is left alone.
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options("A", 5.0), t0);
  ASSERT_NE(desk, nullptr);
  desk->OnRequest(Request("agent", 1), t0);
  ASSERT_TRUE(desk->Decide({"agent", 1}, true, t0).ok());
  desk->OnRequest(Closed("agent", 1, "A"), t0 + seconds(1));
  EXPECT_EQ(desk->pending(), 1u);
  EXPECT_EQ(DueKeys(*desk, t0 + seconds(5)), (std::vector<Key>{{"agent", 1}}));
}

TEST(LabelDesk, CancellationSurvivesRestart) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  const Clock::time_point t0 = Clock::now();
  {
    auto b = MustOpen(Options("B", 5.0, journal), t0);
    ASSERT_NE(b, nullptr);
    b->OnRequest(Request("agent", 1), t0);
    ASSERT_TRUE(b->Decide({"agent", 1}, false, t0).ok());
    b->OnRequest(Closed("agent", 1, "A"), t0 + seconds(1));
    EXPECT_EQ(b->Recent()[0]->note, "taken by A");
  }
  auto b = MustOpen(Options("B", 5.0, journal), t0 + seconds(2));
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(b->pending(), 0u);
  EXPECT_TRUE(b->Due(t0 + seconds(100)).empty());
}

TEST(LabelDesk, JournalReplaySendsEveryUnconfirmedDecisionOnRestart) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  const Clock::time_point t0 = Clock::now();
  {
    auto desk = MustOpen(Options("console", 5.0, journal), t0);
    ASSERT_NE(desk, nullptr);
    EXPECT_TRUE(desk->warnings().empty());
    for (uint64_t uid : {1, 2, 3, 4}) desk->OnRequest(Request("agent", uid), t0);
    ASSERT_TRUE(desk->Decide({"agent", 1}, true, t0).ok());
    ASSERT_TRUE(desk->Decide({"agent", 2}, false, t0 + seconds(1)).ok());
    ASSERT_TRUE(desk->Decide({"agent", 3}, true, t0 + seconds(2)).ok());
    ASSERT_TRUE(desk->Decide({"agent", 4}, true, t0 + seconds(2)).ok());
    ASSERT_TRUE(desk->MarkSent({"agent", 1}, t0 + seconds(5)).ok());
    ASSERT_TRUE(desk->MarkSent({"agent", 4}, t0 + seconds(7)).ok());
    ASSERT_EQ(desk->OnAck(Ack("console", "agent", 4), t0 + seconds(7)), LabelOutcome::kApplied);
    EXPECT_EQ(desk->labeled(), 1);
    auto undone = desk->Undo(t0 + seconds(5));
    ASSERT_TRUE(undone.ok());
    EXPECT_EQ(*undone, Key("agent", 3));
    // "Crash": agent/1 sent but never confirmed (its Label or its LabelAck lost), agent/2 still
    // waiting out its grace, agent/4 confirmed.
  }
  const Clock::time_point t1 = t0 + seconds(100);
  {
    auto desk = MustOpen(Options("console", 5.0, journal), t1);
    ASSERT_NE(desk, nullptr);
    EXPECT_TRUE(desk->warnings().empty()) << AllWarnings(*desk);
    const auto due = desk->Due(t1);  // at once, no second grace period
    ASSERT_EQ(due.size(), 1u);
    EXPECT_EQ(due[0].agent_id, "agent");
    EXPECT_EQ(due[0].episode_uid, 2u);
    EXPECT_FALSE(due[0].success);
    EXPECT_EQ(due[0].labeler_id, "console");
    EXPECT_EQ(desk->pending(), 1u);
    // The sent one was not confirmed: it is written again at once, not taken for done.
    EXPECT_EQ(desk->unconfirmed(), 1u);
    EXPECT_LE(desk->NextWake(), t1);
    const auto resent = desk->TakeResends(t1);
    ASSERT_EQ(resent.size(), 1u);
    EXPECT_EQ(resent[0].episode_uid, 1u);
    EXPECT_TRUE(resent[0].success);
    EXPECT_TRUE(desk->TakeResends(t1 + milliseconds(1999)).empty());
    EXPECT_EQ(desk->TakeResends(t1 + seconds(2)).size(), 1u);  // every resend_s until confirmed
    EXPECT_EQ(desk->labeled(), 0);       // the earlier confirmation was another session's
    const auto recent = desk->Recent();  // newest decision first
    ASSERT_EQ(recent.size(), 3u);
    EXPECT_EQ(recent[0]->key, Key("agent", 4));
    EXPECT_EQ(recent[0]->state, EntryState::kConfirmed);
    EXPECT_EQ(EntryText(*recent[0]), "confirmed (before restart)");
    EXPECT_EQ(recent[1]->key, Key("agent", 2));
    EXPECT_EQ(recent[1]->note, "replayed from journal");
    EXPECT_EQ(recent[1]->instr_id, "agent_2");
    EXPECT_EQ(recent[2]->key, Key("agent", 1));
    EXPECT_EQ(recent[2]->state, EntryState::kSent);
    EXPECT_EQ(EntryText(*recent[2]), "sent, waiting for learner (from before restart)");
    auto u = desk->Undo(t1);
    ASSERT_TRUE(u.ok()) << u.message();
    EXPECT_EQ(*u, Key("agent", 2));
    EXPECT_FALSE(desk->Undo(t1).ok()) << "a sent decision must not be undoable";
    // The learner re-delivers its open requests: only the undone ones are queued again (the
    // confirmed one is remembered as closed, the sent one as decided).
    for (uint64_t uid : {1, 2, 3, 4}) desk->OnRequest(Request("agent", uid), t1);
    EXPECT_EQ(QueueKeys(*desk), (std::vector<Key>{{"agent", 2}, {"agent", 3}}));
  }
  const Clock::time_point t2 = t1 + seconds(100);
  {
    auto desk = MustOpen(Options("console", 5.0, journal), t2);
    ASSERT_NE(desk, nullptr);
    // agent/2 was undone in the previous session; agent/1 is still unconfirmed.
    EXPECT_EQ(desk->pending(), 0u);
    EXPECT_EQ(desk->unconfirmed(), 1u);
    ASSERT_EQ(desk->TakeResends(t2).size(), 1u);
    ASSERT_EQ(desk->OnAck(Ack("console", "agent", 1, LabelOutcome::kDuplicate), t2),
              LabelOutcome::kDuplicate);
    EXPECT_EQ(desk->OnAck(Ack("console", "agent", 1), t2), std::nullopt) << "confirmed twice";
    EXPECT_EQ(desk->labeled(), 1);
  }
  auto desk = MustOpen(Options("console", 5.0, journal), t2 + seconds(1));
  ASSERT_NE(desk, nullptr);
  EXPECT_TRUE(desk->Due(t2 + seconds(1000)).empty());
  EXPECT_TRUE(desk->TakeResends(t2 + seconds(1000)).empty());
  EXPECT_EQ(desk->pending() + desk->unconfirmed(), 0u);
  // Compacted at each restart: all that is left are the two confirmations (as closed requests),
  // and the numbering goes on where it left off (10 records: 4 decided, 2 sent, 2 confirmed, 2
  // undone; resends are not journaled).
  auto c = ReadJournal(journal);
  ASSERT_TRUE(c.ok());
  ASSERT_EQ(c->entries.size(), 2u);
  for (size_t i = 1; i < c->entries.size(); ++i) EXPECT_GT(c->entries[i].seq, c->entries[i - 1].seq);
  EXPECT_EQ(c->entries.back().seq, 10u);
  EXPECT_EQ(c->entries.front().episode_uid, 4u);
  EXPECT_TRUE(c->entries.front().compacted);
  EXPECT_EQ(c->entries.back().kind, JournalEntry::Kind::kConfirmed);
  EXPECT_EQ(c->entries.back().outcome, 1u + static_cast<uint32_t>(LabelOutcome::kDuplicate));
}

TEST(LabelDesk, UndoOfAReplayedDecisionRequeuesIt) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  const Clock::time_point t0 = Clock::now();
  {
    auto desk = MustOpen(Options("console", 5.0, journal), t0);
    ASSERT_NE(desk, nullptr);
    desk->OnRequest(Request("agent", 7, "instr_7"), t0);
    ASSERT_TRUE(desk->Decide({"agent", 7}, true, t0).ok());
  }
  auto desk = MustOpen(Options("console", 5.0, journal), t0 + seconds(1));
  ASSERT_NE(desk, nullptr);
  auto undone = desk->Undo(t0 + seconds(1));
  ASSERT_TRUE(undone.ok()) << undone.message();
  const QueuedRequest* q = desk->Find({"agent", 7});
  ASSERT_NE(q, nullptr);
  EXPECT_EQ(q->request.instr_id, "instr_7");
  // The learner's re-delivery fills in the rest.
  desk->OnRequest(Request("agent", 7, "instr_7"), t0 + seconds(2));
  EXPECT_EQ(desk->Find({"agent", 7})->request.instruction, "walk to the kitchen");
}

// Writes three decisions and returns the byte offsets where each record starts (and the end).
// `legacy`: the same records rewritten in the journal's first format (as a console before the
// record-log format wrote them), the offsets theirs.
std::vector<uint64_t> ThreeDecisions(const std::string& journal, Clock::time_point t0, bool legacy = false) {
  std::vector<uint64_t> offsets;
  {
    auto desk = MustOpen(Options("console", 5.0, journal), t0);
    if (desk == nullptr) return offsets;
    offsets.push_back(GoodBytes(journal));
    for (uint64_t uid : {1, 2, 3}) {
      desk->OnRequest(Request("agent", uid), t0);
      EXPECT_TRUE(desk->Decide({"agent", uid}, uid % 2 == 1, t0).ok());
      offsets.push_back(GoodBytes(journal));
    }
  }
  if (!legacy) return offsets;
  auto c = ReadJournal(journal);
  EXPECT_TRUE(c.ok()) << c.message();
  if (!c.ok()) return {};
  WriteBytes(journal, testing::LegacyJournalBytes(c->entries));
  EXPECT_EQ(GoodBytes(journal), std::filesystem::file_size(journal));
  return testing::RecordStarts(journal);
}

// After damage: a new decision lands right after the good prefix and a further reopen reads it.
void AppendAfterDamageAndReopen(const std::string& journal, std::unique_ptr<LabelDesk> desk,
                                uint64_t good_prefix, size_t good_records, Clock::time_point now) {
  desk->OnRequest(Request("agent", 9), now);
  ASSERT_TRUE(desk->Decide({"agent", 9}, true, now).ok());
  auto c = ReadJournal(journal);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->damage, "");
  ASSERT_EQ(c->entries.size(), good_records + 1);
  EXPECT_GT(c->good_bytes, good_prefix);
  EXPECT_EQ(c->entries.back().episode_uid, 9u);

  desk.reset();  // one desk per journal at a time
  auto again = MustOpen(Options("console", 5.0, journal), now + seconds(1));
  ASSERT_NE(again, nullptr);
  EXPECT_TRUE(again->warnings().empty()) << AllWarnings(*again);
  std::vector<Key> want;
  for (size_t i = 0; i < good_records; ++i) want.emplace_back("agent", i + 1);
  want.emplace_back("agent", 9);
  EXPECT_EQ(DueKeys(*again, now + seconds(1)), want);
}

// `legacy`: the journal is in the first format; the desk converts it as it cuts the damage off.
void TruncatedJournalKeepsTheGoodPrefix(bool legacy) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  const Clock::time_point t0 = Clock::now();
  const auto off = ThreeDecisions(journal, t0, legacy);
  ASSERT_EQ(off.size(), 4u);
  EXPECT_EQ(off[0], legacy ? 0u : testing::kLogHeader.size());
  // Cut the third record in the middle (a crash during its write).
  std::filesystem::resize_file(journal, off[2] + (off[3] - off[2]) / 2);

  const Clock::time_point t1 = t0 + seconds(100);
  auto desk = MustOpen(Options("console", 5.0, journal), t1);
  ASSERT_NE(desk, nullptr);
  ASSERT_EQ(desk->warnings().size(), 2u);  // the damage, and where the damaged file was kept
  EXPECT_NE(desk->warnings()[1].find("copied to"), std::string::npos) << desk->warnings()[1];
  EXPECT_NE(desk->warnings()[0].find("offset " + std::to_string(off[2])), std::string::npos)
      << desk->warnings()[0];
  EXPECT_NE(desk->warnings()[0].find("truncated"), std::string::npos) << desk->warnings()[0];
  const auto due = desk->Due(t1);
  ASSERT_EQ(due.size(), 2u);
  EXPECT_EQ(due[0].episode_uid, 1u);
  EXPECT_TRUE(due[0].success);
  EXPECT_EQ(due[1].episode_uid, 2u);
  EXPECT_FALSE(due[1].success);
  // The damaged tail was cut off on open (a first-format journal: rewritten as a record log of
  // the two good records).
  EXPECT_TRUE(testing::IsRecordLogFile(journal));
  if (!legacy) {
    EXPECT_EQ(std::filesystem::file_size(journal), off[2]);
  }
  EXPECT_EQ(ReadJournal(journal)->entries.size(), 2u);
  EXPECT_EQ(GoodBytes(journal), std::filesystem::file_size(journal));
  AppendAfterDamageAndReopen(journal, std::move(desk), off[2], 2, t1);
}

TEST(LabelDesk, TruncatedJournalKeepsTheGoodPrefix) { TruncatedJournalKeepsTheGoodPrefix(false); }
TEST(LabelDesk, TruncatedLegacyJournalKeepsTheGoodPrefix) { TruncatedJournalKeepsTheGoodPrefix(true); }

void CorruptedMiddleRecordKeepsTheGoodPrefix(bool legacy) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  const Clock::time_point t0 = Clock::now();
  const auto off = ThreeDecisions(journal, t0, legacy);
  ASSERT_EQ(off.size(), 4u);
  std::string bytes = ReadBytes(journal);
  ASSERT_EQ(bytes.size(), off[3]);
  // Inside the second record's body (past its 1-byte varint length, or its 5-byte length and type).
  bytes[off[1] + (legacy ? 3 : 5 + 3)] ^= 0x20;
  WriteBytes(journal, bytes);

  const Clock::time_point t1 = t0 + seconds(100);
  auto desk = MustOpen(Options("console", 5.0, journal), t1);
  ASSERT_NE(desk, nullptr);
  ASSERT_EQ(desk->warnings().size(), 2u);  // the damage, and where the damaged file was kept
  EXPECT_NE(desk->warnings()[1].find("copied to"), std::string::npos) << desk->warnings()[1];
  EXPECT_NE(desk->warnings()[0].find("offset " + std::to_string(off[1])), std::string::npos)
      << desk->warnings()[0];
  EXPECT_NE(desk->warnings()[0].find("checksum"), std::string::npos) << desk->warnings()[0];
  EXPECT_EQ(DueKeys(*desk, t1), (std::vector<Key>{{"agent", 1}}));
  EXPECT_TRUE(testing::IsRecordLogFile(journal));
  if (!legacy) {
    EXPECT_EQ(std::filesystem::file_size(journal), off[1]);
  }
  EXPECT_EQ(ReadJournal(journal)->entries.size(), 1u);
  AppendAfterDamageAndReopen(journal, std::move(desk), off[1], 1, t1);
}

TEST(LabelDesk, CorruptedMiddleRecordKeepsTheGoodPrefix) { CorruptedMiddleRecordKeepsTheGoodPrefix(false); }
TEST(LabelDesk, CorruptedMiddleRecordOfALegacyJournalKeepsTheGoodPrefix) {
  CorruptedMiddleRecordKeepsTheGoodPrefix(true);
}

TEST(Journal, RoundTripsEntriesAndReadsAMissingFileAsEmpty) {
  testing::TempDir dir;
  const std::string path = dir.file("j");
  auto missing = ReadJournal(path);
  ASSERT_TRUE(missing.ok()) << missing.message();
  EXPECT_TRUE(missing->entries.empty());
  EXPECT_EQ(missing->good_bytes, 0u);
  EXPECT_EQ(missing->damage, "");
  {
    auto w = JournalWriter::Open(path, 0);
    ASSERT_TRUE(w.ok()) << w.message();
    JournalEntry e;
    e.kind = JournalEntry::Kind::kSent;
    e.seq = 42;
    e.agent_id = std::string("ag\xff\0nt", 6);  // not UTF-8, embedded NUL
    e.episode_uid = ~uint64_t{0};
    e.instr_id = "instr";
    e.success = true;
    e.unix_ms = 1700000000123;
    ASSERT_TRUE((*w)->Append(e).ok());
    e.kind = JournalEntry::Kind::kDecided;
    e.success = false;
    e.agent_id = "";
    ASSERT_TRUE((*w)->Append(e).ok());
  }
  auto c = ReadJournal(path);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->damage, "");
  EXPECT_EQ(c->good_bytes, std::filesystem::file_size(path));
  ASSERT_EQ(c->entries.size(), 2u);
  EXPECT_EQ(c->entries[0].kind, JournalEntry::Kind::kSent);
  EXPECT_EQ(c->entries[0].seq, 42u);
  EXPECT_EQ(c->entries[0].agent_id, std::string("ag\xff\0nt", 6));
  EXPECT_EQ(c->entries[0].episode_uid, ~uint64_t{0});
  EXPECT_EQ(c->entries[0].instr_id, "instr");
  EXPECT_TRUE(c->entries[0].success);
  EXPECT_EQ(c->entries[0].unix_ms, 1700000000123u);
  EXPECT_EQ(c->entries[1].kind, JournalEntry::Kind::kDecided);
  EXPECT_FALSE(c->entries[1].success);
  EXPECT_EQ(c->entries[1].agent_id, "");
}

TEST(Journal, ReportsBadFramesAndWriterErrors) {
  testing::TempDir dir;
  const std::string path = dir.file("j");
  // An absurd length (a 5-byte varint of 2^32 - 1).
  WriteBytes(path, std::string("\xff\xff\xff\xff\x0f", 5) + std::string(64, 'x'));
  auto c = ReadJournal(path);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->entries.empty());
  EXPECT_NE(c->damage.find("absurd"), std::string::npos) << c->damage;
  EXPECT_NE(c->damage.find("offset 0"), std::string::npos) << c->damage;
  // A varint that never ends within 10 bytes.
  WriteBytes(path, std::string(12, '\xff'));
  c = ReadJournal(path);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(c->damage.find("malformed"), std::string::npos) << c->damage;
  // A length byte and nothing more.
  WriteBytes(path, std::string("\x85", 1));
  c = ReadJournal(path);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(c->damage.find("truncated"), std::string::npos) << c->damage;
  EXPECT_EQ(c->good_bytes, 0u);
  // A directory cannot be read or appended to: errors, naming the file.
  auto rd = ReadJournal(dir.path());
  EXPECT_FALSE(rd.ok());
  auto w = JournalWriter::Open(dir.file("no/such/dir/j"), 0);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.message().find("no/such/dir/j"), std::string::npos) << w.message();
  EXPECT_FALSE(LabelDesk::Open(Options("console", 5.0, dir.file("no/such/dir/j")), Clock::now()).ok());
}

// The same for the record-log format: each way a frame after the header can be bad, and a header
// of another version (refused, not read as damage: a newer build's journal is not cut).
TEST(Journal, ReportsBadRecordLogFrames) {
  testing::TempDir dir;
  const std::string path = dir.file("j");
  JournalEntry e;
  e.kind = JournalEntry::Kind::kDecided;
  e.seq = 1;
  e.agent_id = "agent";
  const std::string good = testing::LogFrame(testing::RecordBody(e));
  const uint64_t after_good = testing::kLogHeader.size() + good.size();
  struct Case {
    std::string bytes, what;
    uint64_t offset;
  };
  std::string absurd;
  testing::AppendLe(uint64_t{1} << 21, 4, &absurd);
  absurd += std::string(64, 'x');
  std::string bad_sum = testing::LogFrame(testing::RecordBody(e));
  bad_sum.back() ^= 1;
  const std::vector<Case> cases = {
      {absurd, "absurd record length 2097152", testing::kLogHeader.size()},
      {good + std::string("\x10\0\0", 3), "truncated record header", after_good},
      {good + good.substr(0, good.size() - 9), "truncated record (", after_good},
      {good + good.substr(0, good.size() - 3), "truncated checksum", after_good},
      {good + bad_sum, "checksum mismatch", after_good},
      {good + testing::LogFrame(testing::RecordBody(e), 7), "unknown record type 7", after_good},
      {good + testing::LogFrame("\xff\xff\xff"), "unparsable record", after_good},
      {good + testing::LogFrame(std::string("\x08\x09", 2)), "unknown record kind 9", after_good},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    WriteBytes(path, testing::kLogHeader + c.bytes);
    auto r = ReadJournal(path);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_FALSE(r->legacy);
    EXPECT_NE(r->damage.find(c.what), std::string::npos) << r->damage;
    EXPECT_NE(r->damage.find("offset " + std::to_string(c.offset)), std::string::npos) << r->damage;
    EXPECT_EQ(r->good_bytes, c.offset);
    EXPECT_EQ(r->entries.size(), c.offset == after_good ? 1u : 0u);
  }
  // The magic alone: a header cut short (RecordLog never leaves one: it creates the file whole).
  WriteBytes(path, "ATENALOG");
  auto r = ReadJournal(path);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_NE(r->damage.find("truncated record-log header"), std::string::npos) << r->damage;
  EXPECT_EQ(r->good_bytes, 0u);
  // Another version: refused with Corruption, and the desk refuses to open it (the file is kept).
  WriteBytes(path, std::string("ATENALOG\2", 9) + good);
  r = ReadJournal(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.code(), StatusCode::kCorruption);
  EXPECT_NE(r.message().find("version 2"), std::string::npos) << r.message();
  auto desk = LabelDesk::Open(Options("console", 5.0, path), Clock::now());
  ASSERT_FALSE(desk.ok());
  EXPECT_EQ(desk.code(), StatusCode::kCorruption);
  EXPECT_EQ(ReadBytes(path), std::string("ATENALOG\2", 9) + good);
}

// A writer's errors carry their kind: a missing directory is NotFound, a held journal
// FailedPrecondition, a record too long to be one InvalidArgument.
TEST(Journal, WriterErrorsHaveTheirCodes) {
  testing::TempDir dir;
  auto missing = JournalWriter::Open(dir.file("no/such/dir/j"), 0);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.code(), StatusCode::kNotFound) << missing.message();
  const std::string path = dir.file("j");
  auto w = JournalWriter::Open(path, 0);
  ASSERT_TRUE(w.ok()) << w.message();
  auto second = JournalWriter::Lock(path);
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.code(), StatusCode::kFailedPrecondition) << second.message();
  JournalEntry e;
  e.instr_id = std::string((1 << 20) + 1, 'x');
  const Status st = (*w)->Append(e);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << st.message();
  EXPECT_NE(st.message().find(path), std::string::npos) << st.message();
  EXPECT_EQ((*w)->size(), testing::kLogHeader.size());
  const Status cut = (*w)->CutTail(100);
  EXPECT_EQ(cut.code(), StatusCode::kFailedPrecondition) << cut.message();
}

TEST(LabelDesk, ASecondDeskOnTheSameJournalIsRefused) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  const Clock::time_point t0 = Clock::now();
  auto first = MustOpen(Options("console", 5.0, journal), t0);
  ASSERT_NE(first, nullptr);
  auto second = LabelDesk::Open(Options("console", 5.0, journal), t0);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.message().find("in use"), std::string::npos) << second.message();
  EXPECT_NE(second.message().find(journal), std::string::npos) << second.message();
  first.reset();
  EXPECT_TRUE(LabelDesk::Open(Options("console", 5.0, journal), t0).ok()) << "the lock goes with the desk";
}

// `legacy`: the valid prefix and the well-framed records in the first format; else in the
// record-log format (the empty prefix then the header alone).
void RandomGarbageJournalNeverCrashes(bool legacy) {
  testing::TempDir dir;
  const std::string journal = dir.file("desk.journal");
  std::mt19937_64 rng(12345);
  // One valid record first, so garbage also follows a good prefix in some runs.
  std::string valid;
  {
    const Clock::time_point t0 = Clock::now();
    auto desk = MustOpen(Options("console", 5.0, journal), t0);
    ASSERT_NE(desk, nullptr);
    desk->OnRequest(Request("agent", 1), t0);
    ASSERT_TRUE(desk->Decide({"agent", 1}, true, t0).ok());
    valid = ReadBytes(journal);
  }
  if (legacy) valid = testing::LegacyJournalBytes(ReadJournal(journal)->entries);
  const std::string empty = legacy ? "" : testing::kLogHeader;
  for (int trial = 0; trial < 200; ++trial) {
    std::string bytes = trial % 2 == 0 ? valid : empty;
    const size_t n = rng() % 300;
    std::string garbage;
    for (size_t i = 0; i < n; ++i) garbage.push_back(static_cast<char>(rng() & 0xff));
    if (trial % 3 == 0 && n > 0 && n < 128) {
      // A well-framed record (right length, right checksum) around a random body: protobuf
      // parsing of garbage must not crash either.
      bytes += legacy ? testing::LegacyFrame(garbage) : testing::LogFrame(garbage);
    } else {
      bytes += garbage;
    }
    WriteBytes(journal, bytes);
    auto c = ReadJournal(journal);
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_LE(c->good_bytes, bytes.size());
    const Clock::time_point now = Clock::now();
    auto desk = LabelDesk::Open(Options("console", 5.0, journal), now);
    ASSERT_TRUE(desk.ok()) << desk.message();
    EXPECT_EQ((*desk)->warnings().empty(), c->damage.empty());
    if (trial % 3 != 0 && n > 0) {
      EXPECT_FALSE(c->damage.empty());  // unframed garbage is damage
    }
    if (trial % 2 == 0) {
      ASSERT_GE(c->entries.size(), 1u);
      EXPECT_EQ(c->entries[0].episode_uid, 1u);
      EXPECT_GE((*desk)->pending(), 1u);
    }
    EXPECT_TRUE(testing::IsRecordLogFile(journal));  // whatever it was, the desk left a record log
  }
}

TEST(LabelDesk, RandomGarbageJournalNeverCrashes) { RandomGarbageJournalNeverCrashes(false); }
TEST(LabelDesk, RandomGarbageLegacyJournalNeverCrashes) { RandomGarbageJournalNeverCrashes(true); }

TEST(LabelDesk, LabelsPerMinute) {
  const Clock::time_point t0 = Clock::now();
  auto desk = MustOpen(Options("console", 0.0), t0);
  ASSERT_NE(desk, nullptr);
  EXPECT_EQ(desk->labels_per_minute(t0), 0.0);
  for (uint64_t uid = 0; uid < 10; ++uid) {
    const Clock::time_point t = t0 + seconds(3 * uid);
    desk->OnRequest(Request("a", uid), t);
    ASSERT_TRUE(desk->Decide({"a", uid}, true, t).ok());
    ASSERT_TRUE(desk->MarkSent({"a", uid}, t).ok());
    if (uid == 0) {
      EXPECT_EQ(desk->labels_per_minute(t), 0.0) << "sent is not labeled until confirmed";
    }
    ASSERT_EQ(desk->OnAck(Ack("console", "a", uid), t), LabelOutcome::kApplied);
  }
  // 10 confirmations in the 30 s since the first: 20 per minute.
  EXPECT_DOUBLE_EQ(desk->labels_per_minute(t0 + seconds(30)), 20.0);
  // 90 s after the first send the last one (at 27 s) has left the minute's window.
  EXPECT_DOUBLE_EQ(desk->labels_per_minute(t0 + seconds(90)), 0.0);
  // At 60 s: sends after 0 s (9 of them) over a full minute.
  EXPECT_DOUBLE_EQ(desk->labels_per_minute(t0 + seconds(60)), 9.0);
  EXPECT_EQ(desk->labeled(), 10);
}

}  // namespace
}  // namespace atena::console
