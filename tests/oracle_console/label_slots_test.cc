// The desk against the wire protocol's details: LabelRequests keyed by (learner_id, slot) with
// slots reused, learner epochs (a restarted learner), and LabelAcks for this and other labelers.
#include <gtest/gtest.h>

#include "oracle_console/label_desk.h"
#include "tests/oracle_console/label_fakes.h"

namespace atena::console {
namespace {

using std::chrono::seconds;

LabelRequestMsg Req(uint32_t slot, const std::string& agent, uint64_t uid, uint64_t epoch = 1,
                    bool open = true, const std::string& closed_by = "") {
  LabelRequestMsg r;
  r.learner_id = "learner";
  r.slot = slot;
  r.learner_epoch = epoch;
  r.agent_id = agent;
  r.episode_uid = uid;
  r.open = open;
  r.closed_by = closed_by;
  r.instr_id = agent + "_" + std::to_string(uid);
  return r;
}

// Epoch 1: that of Req's learner unless a test says otherwise.
LabelAckMsg Ack(const std::string& labeler, const std::string& agent, uint64_t uid, uint64_t epoch = 1,
                LabelOutcome o = LabelOutcome::kApplied) {
  return testing::LabelAckTo(labeler, agent, uid, o, epoch);
}

std::unique_ptr<LabelDesk> Desk(double grace_s = 5.0) {
  DeskOptions o;
  o.labeler_id = "me";
  o.grace_s = grace_s;
  auto d = LabelDesk::Open(o, Clock::now());
  EXPECT_TRUE(d.ok()) << d.message();
  return d.ok() ? std::move(d).value() : nullptr;
}

TEST(LabelSlots, ASlotNamingAnotherEpisodeClosesThePreviousOne) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk();
  desk->OnRequest(Req(0, "a", 1), t0);
  desk->OnRequest(Req(1, "a", 2), t0);
  ASSERT_TRUE(desk->Decide({"a", 2}, true, t0).ok());  // pending in the outbox
  // Slot 0's closing sample was overwritten before we read it: slot 0 now names a/3.
  desk->OnRequest(Req(0, "a", 3), t0 + seconds(1));
  EXPECT_EQ(desk->Find({"a", 1}), nullptr);
  EXPECT_NE(desk->Find({"a", 3}), nullptr);
  // The same for a pending decision: someone else labeled a/2 (or it timed out) and slot 1 moved on.
  desk->OnRequest(Req(1, "a", 4), t0 + seconds(1));
  EXPECT_EQ(desk->pending(), 0u);
  EXPECT_EQ(desk->Recent()[0]->state, EntryState::kCancelled);
  EXPECT_TRUE(desk->Due(t0 + seconds(60)).empty());
  // A late re-delivery of a/1's open sample does not bring it back, nor close slot 0's a/3.
  desk->OnRequest(Req(0, "a", 1), t0 + seconds(2));
  EXPECT_EQ(desk->Find({"a", 1}), nullptr);
  EXPECT_NE(desk->Find({"a", 3}), nullptr);
  EXPECT_EQ(desk->Queue().size(), 2u);
  EXPECT_EQ(desk->sizes().slots, 2u);
  // Closing samples free the slot's entry.
  desk->OnRequest(Req(0, "a", 3, 1, false, "timeout"), t0 + seconds(3));
  desk->OnRequest(Req(1, "a", 4, 1, false, "other"), t0 + seconds(3));
  EXPECT_EQ(desk->sizes().slots, 0u);
  EXPECT_TRUE(desk->Queue().empty());
}

TEST(LabelSlots, TheSameSlotOfAnotherLearnerIsAnotherRequest) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk();
  desk->OnRequest(Req(0, "a", 1), t0);
  LabelRequestMsg other = Req(0, "b", 1);
  other.learner_id = "learner-2";
  desk->OnRequest(other, t0);
  EXPECT_EQ(desk->Queue().size(), 2u);
}

TEST(LabelSlots, ARestartedLearnerMayMoveARequestToAnotherSlot) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk();
  desk->OnRequest(Req(0, "a", 1, /*epoch=*/1), t0);
  desk->OnRequest(Req(1, "a", 2, /*epoch=*/1), t0);
  ASSERT_TRUE(desk->Decide({"a", 2}, false, t0).ok());
  // Epoch 2 numbers its slots afresh: a/2 on slot 0, a/1 on slot 1.
  desk->OnRequest(Req(0, "a", 2, /*epoch=*/2), t0 + seconds(1));
  desk->OnRequest(Req(1, "a", 1, /*epoch=*/2), t0 + seconds(1));
  // a/1 is still queued (re-announced), and the decision for a/2 was kept, not cancelled.
  EXPECT_NE(desk->Find({"a", 1}), nullptr);
  EXPECT_EQ(desk->Find({"a", 2}), nullptr);
  EXPECT_EQ(desk->pending(), 1u);
  EXPECT_EQ(desk->Due(t0 + seconds(5)).size(), 1u);
  // Undone, a/2 is back in the queue: it is still open (on slot 0 now).
  auto u = desk->Undo(t0 + seconds(2));
  ASSERT_TRUE(u.ok()) << u.message();
  EXPECT_NE(desk->Find({"a", 2}), nullptr);
}

TEST(LabelSlots, ARequestClosedByOneIncarnationCanBeReopenedByALaterOne) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk();
  desk->OnRequest(Req(0, "a", 1, 1, false, "timeout"), t0);
  desk->OnRequest(Req(0, "a", 1, 1), t0);  // a stale open sample of the same incarnation
  EXPECT_EQ(desk->Find({"a", 1}), nullptr);
  desk->OnRequest(Req(3, "a", 1, 2), t0 + seconds(1));  // epoch 2 holds it open again
  EXPECT_NE(desk->Find({"a", 1}), nullptr);
}

TEST(LabelAcks, OnlyThisLabelersAckForASentDecisionConfirmsIt) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk(0);
  desk->OnRequest(Req(0, "a", 1), t0);
  desk->OnRequest(Req(1, "a", 2), t0);
  ASSERT_TRUE(desk->Decide({"a", 1}, true, t0).ok());
  // An ack for a decision still pending (never sent by this process) is not a confirmation.
  EXPECT_EQ(desk->OnAck(Ack("me", "a", 1), t0), std::nullopt);
  ASSERT_TRUE(desk->MarkSent({"a", 1}, t0).ok());
  EXPECT_EQ(desk->OnAck(Ack("someone-else", "a", 1), t0), std::nullopt);
  EXPECT_EQ(desk->OnAck(Ack("me", "a", 9), t0), std::nullopt);
  EXPECT_EQ(desk->unconfirmed(), 1u);
  EXPECT_EQ(desk->OnAck(Ack("me", "a", 1), t0), LabelOutcome::kApplied);
  EXPECT_EQ(desk->OnAck(Ack("me", "a", 1), t0), std::nullopt);  // a repeat
  EXPECT_EQ(desk->labeled(), 1);
  EXPECT_EQ(desk->unconfirmed(), 0u);
  EXPECT_EQ(EntryText(*desk->Recent()[0]), "confirmed");
  // Confirmed is closed: its request, re-delivered, is not queued again.
  desk->OnRequest(Req(0, "a", 1), t0);
  EXPECT_EQ(desk->Find({"a", 1}), nullptr);
}

TEST(LabelAcks, ADuplicateOfOurOwnEarlierSendIsShownAsConfirmed) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk(0);
  desk->OnRequest(Req(0, "a", 1), t0);
  ASSERT_TRUE(desk->Decide({"a", 1}, true, t0).ok());
  ASSERT_TRUE(desk->MarkSent({"a", 1}, t0).ok());
  desk->OnRequest(Req(0, "a", 1, 1, false, "me"), t0);  // the learner closed it with our label
  ASSERT_EQ(desk->OnAck(Ack("me", "a", 1, 1, LabelOutcome::kDuplicate), t0), LabelOutcome::kDuplicate);
  EXPECT_EQ(EntryText(*desk->Recent()[0]), "confirmed (applied from an earlier send)");
}

TEST(LabelAcks, ANewEpochInAnAckOrARequestResendsAtOnce) {
  const Clock::time_point t0 = Clock::now();
  auto desk = Desk(0);
  for (uint32_t s = 0; s < 3; ++s) desk->OnRequest(Req(s, "a", s), t0);
  for (uint64_t uid = 0; uid < 3; ++uid) {
    ASSERT_TRUE(desk->Decide({"a", uid}, true, t0).ok());
    ASSERT_TRUE(desk->MarkSent({"a", uid}, t0).ok());
  }
  EXPECT_TRUE(desk->TakeResends(t0 + seconds(1)).empty());
  EXPECT_EQ(desk->NextWake(), t0 + seconds(2));
  // Another labeler's ack from epoch 2: the learner restarted; ours may be gone with it.
  EXPECT_EQ(desk->OnAck(Ack("other", "b", 7, /*epoch=*/2), t0 + seconds(1)), std::nullopt);
  EXPECT_EQ(desk->TakeResends(t0 + seconds(1)).size(), 3u);
  EXPECT_TRUE(desk->TakeResends(t0 + seconds(1)).empty());
  // The same epoch again changes nothing; a request from epoch 3 does.
  desk->OnRequest(Req(5, "c", 1, /*epoch=*/2), t0 + seconds(1));
  EXPECT_TRUE(desk->TakeResends(t0 + seconds(1)).empty());
  desk->OnRequest(Req(5, "c", 1, /*epoch=*/3), t0 + seconds(1));
  EXPECT_EQ(desk->TakeResends(t0 + seconds(1)).size(), 3u);
}

TEST(LabelAcks, ResendPeriodIsValidated) {
  DeskOptions o;
  for (double bad : {0.0, -1.0, 3601.0, std::nan("")}) {
    o.resend_s = bad;
    EXPECT_FALSE(ValidateDeskOptions(o).ok()) << bad;
  }
  o.resend_s = 0.5;
  EXPECT_TRUE(ValidateDeskOptions(o).ok());
  o.max_tombstones = 0;
  EXPECT_FALSE(ValidateDeskOptions(o).ok());
  o.max_tombstones = 1;
  o.tombstone_s = 0;
  EXPECT_FALSE(ValidateDeskOptions(o).ok());
}

}  // namespace
}  // namespace atena::console
