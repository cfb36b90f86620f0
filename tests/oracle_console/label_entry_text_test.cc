// What the "last decisions" rows say: every state a decision reaches through the desk (in this
// session and replayed after a restart), each with the exact text, and no text that says a word
// twice ("undone undone", "sent ... (sent before restart)", "taken by another console (by x)").
#include <gtest/gtest.h>

#include <cctype>
#include <map>
#include <set>

#include "oracle_console/label_desk.h"
#include "tests/oracle_console/label_fakes.h"
#include "tests/support/test_util.h"

namespace atena::console {
namespace {

using std::chrono::seconds;

LabelRequestMsg Request(uint64_t uid, bool open = true, const std::string& closed_by = "") {
  LabelRequestMsg r;
  r.learner_id = "learner";
  r.slot = static_cast<uint32_t>(uid);
  r.agent_id = "agent";
  r.episode_uid = uid;
  r.instr_id = "agent_" + std::to_string(uid);
  r.open = open;
  r.closed_by = closed_by;
  return r;
}

LabelAckMsg Ack(uint64_t uid, LabelOutcome outcome) {
  return testing::LabelAckTo("me", "agent", uid, outcome, 0);
}

Key K(uint64_t uid) { return {"agent", uid}; }

DeskOptions Options(const std::string& journal = "") {
  DeskOptions o;
  o.labeler_id = "me";
  o.grace_s = 5;
  o.history = 20;  // every decision of the test stays visible
  o.journal_path = journal;
  return o;
}

// The newest decision's text for `uid`.
std::string TextOf(const LabelDesk& d, uint64_t uid) {
  for (const DecisionEntry* e : d.Recent())
    if (e->key == K(uid)) return EntryText(*e);
  return "<no decision for " + std::to_string(uid) + ">";
}

std::string RepeatedWord(const std::string& text) {
  std::set<std::string> seen;
  std::string word;
  for (size_t i = 0; i <= text.size(); ++i) {
    const char c = i < text.size() ? text[i] : ' ';
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '-') {
      word += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      continue;
    }
    if (!word.empty() && !seen.insert(word).second) return word;
    word.clear();
  }
  return "";
}

TEST(LabelEntryText, EveryStateReadsOnceAndSaysWhatHappened) {
  testing::TempDir dir;
  const std::string journal = dir.file("me.journal");
  const Clock::time_point t0 = Clock::now();
  std::map<std::string, std::string> shown;  // what → text
  {
    auto opened = LabelDesk::Open(Options(journal), t0);
    ASSERT_TRUE(opened.ok()) << opened.message();
    LabelDesk& d = **opened;
    for (uint64_t uid = 1; uid <= 14; ++uid) d.OnRequest(Request(uid), t0);
    for (uint64_t uid = 1; uid <= 14; ++uid) ASSERT_TRUE(d.Decide(K(uid), uid % 2 == 0, t0).ok());
    shown["pending"] = TextOf(d, 14);
    ASSERT_EQ(*d.Undo(t0), K(14));
    shown["undone"] = TextOf(d, 14);
    for (uint64_t uid = 1; uid <= 8; ++uid) ASSERT_TRUE(d.MarkSent(K(uid), t0).ok());
    shown["sent"] = TextOf(d, 1);
    ASSERT_EQ(d.OnAck(Ack(1, LabelOutcome::kApplied), t0), LabelOutcome::kApplied);
    shown["confirmed"] = TextOf(d, 1);
    d.OnRequest(Request(2, false, "console-2"), t0);  // another console's label closed it first
    ASSERT_EQ(d.OnAck(Ack(2, LabelOutcome::kDuplicate), t0), LabelOutcome::kDuplicate);
    shown["duplicate, closed by another"] = TextOf(d, 2);
    ASSERT_EQ(d.OnAck(Ack(3, LabelOutcome::kDuplicate), t0), LabelOutcome::kDuplicate);
    shown["duplicate, closer unknown"] = TextOf(d, 3);
    ASSERT_FALSE(d.TakeResends(t0 + seconds(3)).empty());
    ASSERT_EQ(d.OnAck(Ack(4, LabelOutcome::kDuplicate), t0 + seconds(3)), LabelOutcome::kDuplicate);
    shown["duplicate after a resend"] = TextOf(d, 4);
    d.OnRequest(Request(5, false, "me"), t0 + seconds(3));  // ours was applied; its ack got lost
    ASSERT_EQ(d.OnAck(Ack(5, LabelOutcome::kDuplicate), t0 + seconds(3)), LabelOutcome::kDuplicate);
    shown["duplicate of our own"] = TextOf(d, 5);
    ASSERT_EQ(d.OnAck(Ack(6, LabelOutcome::kUnknown), t0 + seconds(3)), LabelOutcome::kUnknown);
    shown["unknown"] = TextOf(d, 6);
    d.OnRequest(Request(9, false, "console-2"), t0 + seconds(3));
    shown["cancelled, taken"] = TextOf(d, 9);
    d.OnRequest(Request(10, false, "timeout"), t0 + seconds(3));
    shown["cancelled, timed out"] = TextOf(d, 10);
    d.OnRequest(Request(11, false, ""), t0 + seconds(3));
    shown["cancelled, closer unknown"] = TextOf(d, 11);
    // The learner's labeler filter refuses our labels (gold accuracy below its threshold).
    ASSERT_EQ(d.OnAck(Ack(8, LabelOutcome::kRejected), t0 + seconds(3)), LabelOutcome::kRejected);
    shown["refused"] = TextOf(d, 8);
    // Left: 7 sent; 12, 13 pending.
  }
  {
    DeskOptions o = Options(journal);
    auto opened = LabelDesk::Open(o, t0 + seconds(10));
    ASSERT_TRUE(opened.ok()) << opened.message();
    LabelDesk& d = **opened;
    shown["replayed pending"] = TextOf(d, 13);
    shown["replayed sent"] = TextOf(d, 7);
    shown["replayed confirmed"] = TextOf(d, 1);
    shown["replayed unknown"] = TextOf(d, 6);
    shown["replayed cancelled"] = TextOf(d, 11);
    shown["replayed refused"] = TextOf(d, 8);
    ASSERT_EQ(*d.Undo(t0 + seconds(10)), K(13));
    shown["replayed, then undone"] = TextOf(d, 13);
  }
  {
    auto opened = LabelDesk::Open(Options(), t0);  // no acknowledgements: a write is all there is
    ASSERT_TRUE(opened.ok());
    LabelDesk& d = **opened;
    d.OnRequest(Request(1), t0);
    ASSERT_TRUE(d.Decide(K(1), true, t0).ok());
    ASSERT_TRUE(d.MarkSent(K(1), t0).ok());
    ASSERT_TRUE(d.ConfirmUnacked(K(1), t0).ok());
    shown["unacked"] = TextOf(d, 1);
  }

  const std::map<std::string, std::string> expected = {
      {"pending", "pending, undo with u"},
      {"undone", "undone"},
      {"sent", "sent, waiting for learner"},
      {"confirmed", "confirmed"},
      {"duplicate, closed by another", "taken by console-2"},
      {"duplicate, closer unknown", "taken by another console"},
      {"duplicate after a resend", "taken by another console (or an earlier send of ours)"},
      {"duplicate of our own", "confirmed (applied from an earlier send)"},
      {"unknown", "learner did not know it (timed out or never requested)"},
      {"cancelled, taken", "cancelled (taken by console-2)"},
      {"cancelled, timed out", "cancelled (timed out)"},
      {"cancelled, closer unknown", "cancelled (closed by the learner)"},
      {"replayed pending", "pending, undo with u (replayed from journal)"},
      {"replayed sent", "sent, waiting for learner (from before restart)"},
      {"replayed confirmed", "confirmed (before restart)"},
      {"replayed unknown", "learner did not know it (before restart)"},
      {"replayed cancelled", "cancelled (before restart)"},
      {"replayed, then undone", "undone"},
      {"unacked", "sent (no confirmation channel)"},
      {"refused", "refused by the learner (gold checks put this labeler below threshold)"},
      {"replayed refused", "refused by the learner (before restart)"},
  };
  EXPECT_EQ(shown, expected);
  for (const auto& [what, text] : shown) EXPECT_EQ(RepeatedWord(text), "") << what << ": \"" << text << "\"";
}

// Whatever a note says, the row does not repeat the state's own words.
TEST(LabelEntryText, ANoteThatRepeatsTheStateIsLeftOut) {
  DecisionEntry e;
  e.state = EntryState::kUndone;
  e.note = "undone";
  EXPECT_EQ(EntryText(e), "undone");
  e.state = EntryState::kSent;
  e.note = "waiting for learner";
  EXPECT_EQ(EntryText(e), "sent, waiting for learner");
  e.note = "resent twice";
  EXPECT_EQ(EntryText(e), "sent, waiting for learner (resent twice)");
}

}  // namespace
}  // namespace atena::console
