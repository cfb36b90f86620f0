// The journal over a long shift: 10,000 decisions through a desk whose journal is compacted while
// it runs (decided, sent and confirmed; some undone, some taken by another labeler, some acks
// lost; some left unsent or unconfirmed). The file must stay under the bound label_desk.h states
// the whole time, and a restart must find every unsent and every sent-unconfirmed decision, and
// nothing that was confirmed. A compaction killed between any two of its steps (the new file torn,
// complete, renamed, synced) loses nothing either, and the lock holds across every rename.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>

#include "oracle_console/journal.h"
#include "oracle_console/label_desk.h"
#include "tests/oracle_console/crash_points.h"
#include "tests/oracle_console/label_fakes.h"

namespace atena::console {
namespace {

constexpr uint64_t kMaxFrame = 64;  // the longest record these tests write, framed (checked below)

LabelRequestMsg Request(uint64_t uid, bool open = true, const std::string& closed_by = "") {
  LabelRequestMsg r;
  r.learner_id = "learner";
  r.learner_epoch = 1;
  r.slot = static_cast<uint32_t>(uid);  // never reused: a reused slot would close the previous request
  r.agent_id = "agent";
  r.episode_uid = uid;
  r.instr_id = "agent_" + std::to_string(uid);
  r.open = open;
  r.closed_by = closed_by;
  return r;
}

Key K(uint64_t uid) { return {"agent", uid}; }

// What the desk must hold: updated before each call that journals (so that a crash inside the
// call, after its record is durable, finds it already counted).
struct Model {
  std::set<uint64_t> unsent, unconfirmed, confirmed, requeued, cancelled;
  std::map<uint64_t, int> confirmations;  // outcomes OnAck returned, per episode
  long decisions = 0;

  void Save(const std::string& path) const {
    std::ofstream out(path);
    for (const auto* s : {&unsent, &unconfirmed, &confirmed}) {
      out << s->size();
      for (uint64_t u : *s) out << ' ' << u;
      out << '\n';
    }
  }
  static Model Load(const std::string& path) {
    Model m;
    std::ifstream in(path);
    for (auto* s : {&m.unsent, &m.unconfirmed, &m.confirmed}) {
      size_t n = 0;
      in >> n;
      for (size_t i = 0; i < n; ++i) {
        uint64_t u = 0;
        in >> u;
        s->insert(u);
      }
    }
    return m;
  }
};

// A labeler's shift: one episode after another, each with a fate chosen by `fate(uid)` in [0, 100).
//   [0, 60)  decided, sent, confirmed          [60, 70) undone, decided again, sent, confirmed
//   [70, 75) undone, left in the queue          [75, 80) taken by another labeler while pending
//   [80, 90) sent, ack lost, resent, confirmed  [90, 95) sent, taken by another, duplicate ack
//   [95, 98) sent, never confirmed              [98, 100) decided, never sent
class Shift {
 public:
  Shift(LabelDesk* desk, Model* m, Clock::time_point* now, std::function<int(uint64_t)> fate)
      : desk_(desk), m_(m), now_(now), fate_(std::move(fate)) {}

  void Episode(uint64_t uid) {
    *now_ += std::chrono::milliseconds(10);
    desk_->OnRequest(Request(uid), *now_);
    const int f = fate_(uid);
    Decide(uid);
    if (f < 60) {
      Send(uid);
      Ack(uid, LabelOutcome::kApplied);
    } else if (f < 75) {
      m_->unsent.erase(uid);
      auto u = desk_->Undo(*now_);
      ASSERT_TRUE(u.ok()) << u.message();
      ASSERT_EQ(*u, K(uid));
      if (f >= 70) {
        m_->requeued.insert(uid);
        return;
      }
      Decide(uid);
      Send(uid);
      Ack(uid, LabelOutcome::kApplied);
    } else if (f < 80) {
      m_->unsent.erase(uid);
      m_->cancelled.insert(uid);
      desk_->OnRequest(Request(uid, false, "other"), *now_);
      ASSERT_EQ(desk_->Recent()[0]->state, EntryState::kCancelled);
    } else if (f < 90) {
      Send(uid);
      *now_ += std::chrono::seconds(2);  // the ack never came: resent after resend_s
      bool resent = false;
      for (const LabelMsg& l : desk_->TakeResends(*now_)) resent |= l.episode_uid == uid;
      ASSERT_TRUE(resent) << uid;
      Ack(uid, LabelOutcome::kApplied);
      ASSERT_EQ(desk_->OnAck(testing::LabelAckTo("me", "agent", uid, LabelOutcome::kApplied, 1), *now_),
                std::nullopt)
          << "confirmed twice: " << uid;
    } else if (f < 95) {
      Send(uid);
      desk_->OnRequest(Request(uid, false, "other"), *now_);  // sent: the learner's answer decides
      Ack(uid, LabelOutcome::kDuplicate);
    } else if (f < 98) {
      Send(uid);
    }
  }

 private:
  void Decide(uint64_t uid) {
    m_->unsent.insert(uid);
    ++m_->decisions;
    const Status st = desk_->Decide(K(uid), uid % 2 == 1, *now_);
    ASSERT_TRUE(st.ok()) << st.message();
  }
  void Send(uint64_t uid) {
    m_->unsent.erase(uid);
    m_->unconfirmed.insert(uid);
    const Status st = desk_->MarkSent(K(uid), *now_);
    ASSERT_TRUE(st.ok()) << st.message();
  }
  void Ack(uint64_t uid, LabelOutcome outcome) {
    m_->unconfirmed.erase(uid);
    m_->confirmed.insert(uid);
    const auto got = desk_->OnAck(testing::LabelAckTo("me", "agent", uid, outcome, 1), *now_);
    ASSERT_EQ(got, outcome) << uid;
    ++m_->confirmations[uid];
    if (outcome == LabelOutcome::kApplied) desk_->OnRequest(Request(uid, false, "me"), *now_);
  }

  LabelDesk* desk_;
  Model* m_;
  Clock::time_point* now_;
  std::function<int(uint64_t)> fate_;
};

int RoundRobin(uint64_t uid) { return static_cast<int>(uid % 100); }

DeskOptions Options(const std::string& journal, uint64_t compact_bytes) {
  DeskOptions o;
  o.labeler_id = "me";
  o.grace_s = 5;
  o.resend_s = 2;
  o.history = 10;
  o.max_tombstones = 200;
  o.journal_path = journal;
  o.journal_compact_bytes = compact_bytes;
  return o;
}

std::unique_ptr<LabelDesk> MustOpen(const DeskOptions& o, Clock::time_point now) {
  auto d = LabelDesk::Open(o, now);
  EXPECT_TRUE(d.ok()) << d.message();
  return d.ok() ? std::move(d).value() : nullptr;
}

std::set<uint64_t> Uids(const std::vector<LabelMsg>& labels) {
  std::set<uint64_t> out;
  for (const LabelMsg& l : labels) out.insert(l.episode_uid);
  return out;
}

// The longest framed record of a journal.
uint64_t LongestFrame(const std::string& path) {
  const std::vector<uint64_t> starts = testing::RecordStarts(path);
  uint64_t longest = 0;
  for (size_t i = 1; i < starts.size(); ++i) longest = std::max(longest, starts[i] - starts[i - 1]);
  return longest;
}

// After a restart: exactly the unsent decisions are due, exactly the unconfirmed ones resent,
// and none that was confirmed comes back.
void ExpectReplayed(LabelDesk& desk, const Model& m, Clock::time_point now) {
  EXPECT_EQ(desk.pending(), m.unsent.size());
  EXPECT_EQ(desk.unconfirmed(), m.unconfirmed.size());
  EXPECT_EQ(Uids(desk.Due(now)), m.unsent);
  EXPECT_EQ(Uids(desk.TakeResends(now)), m.unconfirmed);
  EXPECT_EQ(desk.labeled(), 0);
}

struct ShiftResult {
  uint64_t peak_bytes = 0, final_bytes = 0;
  size_t peak_open = 0;
  JournalStats stats;
};

// Runs the round-robin shift until `decisions` decisions, checking the journal's length after
// every episode.
ShiftResult RunShift(LabelDesk& desk, Model& m, Clock::time_point& now, long decisions,
                     const std::string& path) {
  ShiftResult r;
  Shift shift(&desk, &m, &now, RoundRobin);
  for (uint64_t uid = 0; m.decisions < decisions; ++uid) {
    shift.Episode(uid);
    if (::testing::Test::HasFatalFailure()) return r;
    r.peak_bytes = std::max(r.peak_bytes, desk.journal_bytes());
    r.peak_open = std::max(r.peak_open, desk.pending() + desk.unconfirmed());
    if (uid % 1000 == 0) {
      EXPECT_EQ(desk.journal_bytes(), std::filesystem::file_size(path));
    }
  }
  r.final_bytes = desk.journal_bytes();
  r.stats = desk.journal_stats();
  EXPECT_EQ(desk.journal_bytes(), std::filesystem::file_size(path));
  return r;
}

TEST(LabelJournalCompact, TenThousandDecisionsStayBoundedAndNothingOpenIsLost) {
  testing::FastTempDir dir;
  const Clock::time_point t0 = Clock::now();
  constexpr uint64_t kCompactBytes = 64 << 10;

  // The same shift on an append-only journal: what compaction saves.
  uint64_t append_only_bytes = 0;
  {
    Model m;
    Clock::time_point now = t0;
    auto desk = MustOpen(Options(dir.file("plain.journal"), 0), now);
    ASSERT_NE(desk, nullptr);
    const ShiftResult r = RunShift(*desk, m, now, 10000, dir.file("plain.journal"));
    ASSERT_FALSE(HasFatalFailure());
    EXPECT_EQ(r.stats.compactions, 0u);
    append_only_bytes = r.final_bytes;
  }

  const std::string path = dir.file("me.journal");
  const DeskOptions o = Options(path, kCompactBytes);
  Model m;
  Clock::time_point now = t0;
  ShiftResult r;
  {
    auto desk = MustOpen(o, now);
    ASSERT_NE(desk, nullptr);
    r = RunShift(*desk, m, now, 10000, path);
    ASSERT_FALSE(HasFatalFailure());
    EXPECT_TRUE(desk->warnings().empty());
    EXPECT_LE(desk->sizes().journal_digest, r.peak_open + o.history + o.max_tombstones);
  }
  EXPECT_GE(m.decisions, 10000);
  EXPECT_FALSE(m.unsent.empty());
  EXPECT_FALSE(m.unconfirmed.empty());
  const uint64_t longest = LongestFrame(path);
  EXPECT_LE(longest, kMaxFrame);
  RecordProperty("longest_frame_bytes", static_cast<int>(longest));
  // label_desk.h's bound: after a compaction (2 × open + history + max_tombstones) records; in
  // between, at most the larger of the threshold and twice that, plus one record.
  const uint64_t compacted_bound = (2 * r.peak_open + o.history + o.max_tombstones) * kMaxFrame;
  const uint64_t bound = std::max(kCompactBytes, 2 * compacted_bound) + kMaxFrame;
  EXPECT_LE(r.peak_bytes, bound);
  EXPECT_LE(r.stats.last_after_bytes, compacted_bound);
  EXPECT_GT(r.stats.compactions, 10u);
  EXPECT_GT(append_only_bytes, 5 * bound) << "the shift is too short to show anything";
  for (const auto& [uid, n] : m.confirmations) EXPECT_EQ(n, 1) << "episode " << uid << " confirmed twice";
  EXPECT_EQ(m.confirmations.size(), m.confirmed.size());
  RecordProperty("decisions", static_cast<int>(m.decisions));
  RecordProperty("append_only_bytes", static_cast<int>(append_only_bytes));
  RecordProperty("peak_bytes", static_cast<int>(r.peak_bytes));
  RecordProperty("bound_bytes", static_cast<int>(bound));
  RecordProperty("compactions", static_cast<int>(r.stats.compactions));
  RecordProperty("last_compaction_before_bytes", static_cast<int>(r.stats.last_before_bytes));
  RecordProperty("last_compaction_after_bytes", static_cast<int>(r.stats.last_after_bytes));
  RecordProperty("last_compaction_records", static_cast<int>(r.stats.last_records));
  RecordProperty("last_compaction_us", static_cast<int>(r.stats.last_ms * 1000));
  RecordProperty("peak_open", static_cast<int>(r.peak_open));
  RecordProperty("unsent", static_cast<int>(m.unsent.size()));
  RecordProperty("unconfirmed", static_cast<int>(m.unconfirmed.size()));

  // Restarted: compacted again on open; every open decision is back, nothing confirmed is.
  const auto t1 = std::chrono::steady_clock::now();
  auto desk = MustOpen(o, now);
  const double open_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  ASSERT_NE(desk, nullptr);
  RecordProperty("reopen_us", static_cast<int>(open_ms * 1000));
  RecordProperty("reopened_bytes", static_cast<int>(desk->journal_bytes()));
  EXPECT_TRUE(desk->warnings().empty());
  EXPECT_FALSE(std::filesystem::exists(JournalWriter::TempPath(path)));
  ExpectReplayed(*desk, m, now);
  // What the file holds: the open decisions' records and the finished ones still needed, one each.
  auto c = ReadJournal(path);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->damage, "");
  std::map<uint64_t, int> finished;
  size_t decided = 0, sent = 0;
  for (const JournalEntry& e : c->entries) {
    if (e.kind == JournalEntry::Kind::kDecided) ++decided;
    if (e.kind == JournalEntry::Kind::kSent) ++sent;
    if (e.kind == JournalEntry::Kind::kConfirmed || e.kind == JournalEntry::Kind::kCancelled) {
      EXPECT_TRUE(e.compacted);
      ++finished[e.episode_uid];
      EXPECT_TRUE(m.confirmed.count(e.episode_uid) + m.cancelled.count(e.episode_uid) == 1) << e.episode_uid;
    }
    EXPECT_NE(e.kind, JournalEntry::Kind::kUndone);
  }
  EXPECT_EQ(decided, m.unsent.size() + m.unconfirmed.size());
  EXPECT_EQ(sent, m.unconfirmed.size());
  EXPECT_LE(finished.size(), o.history + o.max_tombstones);
  for (const auto& [uid, n] : finished) EXPECT_EQ(n, 1) << uid;
  // The newest confirmations are still remembered as closed (a late re-delivery is ignored) and
  // not confirmed again; the undone ones left in the queue come back when the learner announces them.
  int checked = 0;
  for (auto it = m.confirmed.rbegin(); it != m.confirmed.rend() && checked < 50; ++it, ++checked) {
    desk->OnRequest(Request(*it), now);
    EXPECT_EQ(desk->Find(K(*it)), nullptr) << *it;
    EXPECT_EQ(desk->OnAck(testing::LabelAckTo("me", "agent", *it, LabelOutcome::kApplied, 1), now),
              std::nullopt);
  }
  for (uint64_t uid : m.requeued) desk->OnRequest(Request(uid), now);
  EXPECT_EQ(desk->Queue().size(), m.requeued.size());
  // And they all reach the learner once.
  for (uint64_t uid : m.unsent) ASSERT_TRUE(desk->MarkSent(K(uid), now).ok());
  for (uint64_t uid : m.unsent) m.unconfirmed.insert(uid);
  for (uint64_t uid : m.unconfirmed)
    EXPECT_EQ(desk->OnAck(testing::LabelAckTo("me", "agent", uid, LabelOutcome::kApplied, 1), now),
              LabelOutcome::kApplied);
  EXPECT_EQ(desk->labeled(), static_cast<long>(m.unconfirmed.size()));
  EXPECT_EQ(desk->pending() + desk->unconfirmed(), 0u);
}

// Replaying a compacted journal gives what replaying the original gives: the same open decisions
// (sent or not) in the same order, the same finished ones shown and remembered; compacting it
// again changes nothing.
TEST(LabelJournalCompact, ACompactedJournalReplaysAsTheOriginal) {
  testing::FastTempDir dir;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const std::string path = dir.file("j" + std::to_string(seed));
    DeskOptions o = Options(path, 0);
    o.max_tombstones = 30;
    Model m;
    Clock::time_point now = Clock::now();
    {
      auto desk = MustOpen(o, now);
      ASSERT_NE(desk, nullptr);
      std::mt19937 rng(seed);
      Shift shift(desk.get(), &m, &now, [&](uint64_t) { return static_cast<int>(rng() % 100); });
      for (uint64_t uid = 0; uid < 300; ++uid) {
        shift.Episode(uid);
        ASSERT_FALSE(HasFatalFailure());
      }
    }
    const DigestLimits limits{o.history, o.max_tombstones, static_cast<uint64_t>(o.tombstone_s * 1000)};
    auto c = ReadJournal(path);
    ASSERT_TRUE(c.ok()) << c.message();
    JournalDigest original(limits), compacted(limits), twice(limits);
    for (const JournalEntry& e : c->entries) original.Add(e);
    const uint64_t wall = c->entries.back().unix_ms + 1;
    const std::vector<JournalEntry> once = original.Compacted(wall);
    EXPECT_LT(once.size(), c->entries.size() / 3);
    for (const JournalEntry& e : once) compacted.Add(e);
    const std::vector<JournalEntry> again = compacted.Compacted(wall);
    for (const JournalEntry& e : again) twice.Add(e);
    ASSERT_EQ(again.size(), once.size());
    for (size_t i = 0; i < once.size(); ++i) {
      EXPECT_EQ(again[i].kind, once[i].kind) << i;
      EXPECT_EQ(again[i].episode_uid, once[i].episode_uid) << i;
      EXPECT_EQ(again[i].seq, once[i].seq) << i;
    }
    EXPECT_EQ(once.back().seq, original.max_seq()) << "numbering goes on where it left off";

    for (const JournalDigest* d : {&compacted, &twice}) {
      const auto a = original.open(), b = d->open();
      ASSERT_EQ(a.size(), b.size());
      EXPECT_EQ(a.size(), m.unsent.size() + m.unconfirmed.size());
      for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(b[i]->decided.episode_uid, a[i]->decided.episode_uid) << i;
        EXPECT_EQ(b[i]->decided.success, a[i]->decided.success) << i;
        EXPECT_EQ(b[i]->sent.has_value(), a[i]->sent.has_value()) << i;
        EXPECT_EQ(a[i]->sent.has_value(), m.unconfirmed.count(a[i]->decided.episode_uid) == 1) << i;
      }
      const auto ka = original.Kept(wall), kb = d->Kept(wall);
      ASSERT_EQ(ka.size(), kb.size());
      EXPECT_EQ(ka.size(), std::max(o.history, o.max_tombstones));
      for (size_t i = 0; i < ka.size(); ++i) {
        EXPECT_EQ(kb[i].record.episode_uid, ka[i].record.episode_uid) << i;
        EXPECT_EQ(kb[i].record.kind, ka[i].record.kind) << i;
        EXPECT_EQ(kb[i].record.outcome, ka[i].record.outcome) << i;
        EXPECT_EQ(kb[i].record.success, ka[i].record.success) << i;
        EXPECT_EQ(kb[i].shown, ka[i].shown) << i;
        EXPECT_EQ(kb[i].tombstone, ka[i].tombstone) << i;
      }
    }
    // Past the tombstones' time only the shown ones are left.
    EXPECT_EQ(original.Kept(wall + limits.tombstone_ms + 1).size(), o.history);
  }
}

using testing::CrashPoint;
using testing::InChild;

TEST(LabelJournalCompact, ACompactionKilledAtAnyStepLosesNothing) {
  for (const CrashPoint& p : testing::kRewriteCrashPoints) {
    for (bool while_running : {false, true}) {
      SCOPED_TRACE(std::string(p.name) + (while_running ? ", while running" : ", on open"));
      testing::FastTempDir dir;
      const std::string path = dir.file("me.journal"), saved = dir.file("model");
      const Clock::time_point t0 = Clock::now();
      const int code = InChild([&] {
        Model m;
        Clock::time_point now = t0;
        bool armed = false;  // once there are decisions of every kind (or for the open's compaction)
        DeskOptions o = Options(path, while_running ? 4096 : 0);
        o.rewrite_hook = [&](RewriteStep step, const std::string& temp) {
          if (step != p.step || !armed) return;
          if (p.torn) std::filesystem::resize_file(temp, std::filesystem::file_size(temp) / 2);
          m.Save(saved);
          ::_exit(0);
        };
        if (!while_running) {
          // A shift on an append-only journal, then a restart that compacts it.
          DeskOptions plain = o;
          plain.rewrite_hook = nullptr;
          {
            auto desk = LabelDesk::Open(plain, now);
            if (!desk.ok()) ::_exit(4);
            Shift shift(desk->get(), &m, &now, RoundRobin);
            for (uint64_t uid = 0; uid < 600; ++uid) shift.Episode(uid);
          }
          armed = true;
          auto desk = LabelDesk::Open(o, now);
          ::_exit(desk.ok() ? 3 : 4);
        }
        auto desk = LabelDesk::Open(o, now);
        if (!desk.ok()) ::_exit(4);
        Shift shift(desk->get(), &m, &now, RoundRobin);
        for (uint64_t uid = 0; uid < 2000; ++uid) {
          armed = uid >= 500;
          shift.Episode(uid);
        }
      });
      ASSERT_EQ(code, 0) << "the child did not die at the crash point (3: never reached, 4: open failed)";
      const bool before_rename = p.step == RewriteStep::kWritten || p.step == RewriteStep::kSynced;
      EXPECT_EQ(std::filesystem::exists(JournalWriter::TempPath(path)), before_rename);
      const Model m = Model::Load(saved);
      EXPECT_FALSE(m.unsent.empty());
      EXPECT_FALSE(m.unconfirmed.empty());

      auto desk = MustOpen(Options(path, 4096), t0);
      ASSERT_NE(desk, nullptr);
      EXPECT_FALSE(std::filesystem::exists(JournalWriter::TempPath(path)));
      std::string warnings;
      for (const auto& w : desk->warnings()) warnings += w + "\n";
      EXPECT_EQ(warnings.find("damaged") != std::string::npos, false) << warnings;
      EXPECT_EQ(warnings.find("unfinished compaction") != std::string::npos, before_rename) << warnings;
      ExpectReplayed(*desk, m, t0);
    }
  }
}

// One process at a time, across every rename: whoever opens the journal while (or after) the
// holder compacts it is refused, until the holder lets go.
TEST(LabelJournalCompact, TheLockHoldsAcrossCompactions) {
  testing::FastTempDir dir;
  const std::string path = dir.file("me.journal");
  DeskOptions o = Options(path, 4096);
  std::vector<std::string> let_in;
  int steps = 0;
  o.rewrite_hook = [&](RewriteStep step, const std::string&) {
    ++steps;
    if (auto w = JournalWriter::Lock(path); w.ok())
      let_in.push_back("writer at step " + std::to_string(int(step)));
    if (auto d = LabelDesk::Open(Options(path, 0), Clock::now()); d.ok())
      let_in.push_back("desk at step " + std::to_string(int(step)));
  };
  Model m;
  Clock::time_point now = Clock::now();
  auto desk = MustOpen(o, now);
  ASSERT_NE(desk, nullptr);
  Shift shift(desk.get(), &m, &now, RoundRobin);
  for (uint64_t uid = 0; desk->journal_stats().compactions < 3 && uid < 2000 && let_in.empty(); ++uid) {
    shift.Episode(uid);
    ASSERT_FALSE(HasFatalFailure());
  }
  ASSERT_TRUE(let_in.empty()) << let_in.front();
  EXPECT_EQ(steps, 3 * 4);
  auto second = LabelDesk::Open(Options(path, 0), now);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.message().find("in use"), std::string::npos) << second.message();
  desk.reset();
  auto after = LabelDesk::Open(Options(path, 0), now);
  ASSERT_TRUE(after.ok()) << after.message();
  ExpectReplayed(**after, m, now);
}

TEST(LabelJournalCompact, ValidatesTheThreshold) {
  DeskOptions o;
  EXPECT_TRUE(ValidateDeskOptions(o).ok());
  o.journal_compact_bytes = 0;  // only on open
  EXPECT_TRUE(ValidateDeskOptions(o).ok());
  o.journal_compact_bytes = 4096;
  EXPECT_TRUE(ValidateDeskOptions(o).ok());
  for (uint64_t bad : {uint64_t{1}, uint64_t{4095}, (uint64_t{1} << 30) + 1}) {
    o.journal_compact_bytes = bad;
    const Status st = ValidateDeskOptions(o);
    EXPECT_FALSE(st.ok()) << bad;
    EXPECT_NE(st.message().find("journal_compact_bytes"), std::string::npos) << st.message();
  }
}

}  // namespace
}  // namespace atena::console
