// The journal's move onto common/core/record_log.h: a journal in the first format (written here by
// a copy of that format's writer, tests/oracle_console/journal_formats.h) replays exactly as the
// same records in the record-log format do, and the desk leaves it converted; a conversion killed
// between any two of its steps (the new file torn, complete, synced, renamed, the directory
// synced) leaves a journal that replays the same decisions, each exactly once.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <ostream>
#include <set>
#include <tuple>

#include "oracle_console/journal.h"
#include "oracle_console/label_desk.h"
#include "tests/oracle_console/crash_points.h"
#include "tests/oracle_console/journal_formats.h"
#include "tests/oracle_console/label_fakes.h"

namespace atena::console {
namespace {

using std::chrono::seconds;

LabelRequestMsg Request(uint64_t uid, bool open = true, const std::string& closed_by = "") {
  LabelRequestMsg r;
  r.learner_id = "learner";
  r.learner_epoch = 1;
  r.slot = static_cast<uint32_t>(uid);
  r.agent_id = "agent";
  r.episode_uid = uid;
  r.instr_id = "agent_" + std::to_string(uid);
  r.open = open;
  r.closed_by = closed_by;
  return r;
}

Key K(uint64_t uid) { return {"agent", uid}; }

DeskOptions Options(const std::string& journal) {
  DeskOptions o;
  o.labeler_id = "me";
  o.grace_s = 5;
  o.resend_s = 2;
  o.history = 10;
  o.max_tombstones = 200;
  o.journal_path = journal;
  o.journal_compact_bytes = 0;  // only on open
  return o;
}

// A shift on a journal, every kind of record in it, by fate = uid % 8:
//   0, 7 sent and confirmed       1 undone (back in the queue)    2 taken by another labeler
//   3 sent, never confirmed       4 decided, never sent           5 undone, decided again, confirmed
//   6 sent, a duplicate
// `open_only`: only fates 3 and 4 (a journal with nothing a compaction would drop).
void WriteShift(const std::string& path, Clock::time_point now, int episodes, bool open_only = false) {
  auto d = LabelDesk::Open(Options(path), now);
  ASSERT_TRUE(d.ok()) << d.message();
  LabelDesk& desk = **d;
  for (uint64_t uid = 0; uid < static_cast<uint64_t>(episodes); ++uid) {
    const uint64_t fate = open_only ? 3 + uid % 2 : uid % 8;
    desk.OnRequest(Request(uid), now);
    ASSERT_TRUE(desk.Decide(K(uid), uid % 3 == 0, now).ok());
    if (fate == 1 || fate == 5) {
      ASSERT_TRUE(desk.Undo(now).ok());
      if (fate == 1) continue;
      ASSERT_TRUE(desk.Decide(K(uid), true, now).ok());
    }
    if (fate == 2) {
      desk.OnRequest(Request(uid, false, "other"), now);
      continue;
    }
    if (fate == 4) continue;
    ASSERT_TRUE(desk.MarkSent(K(uid), now).ok());
    if (fate == 3) continue;
    const LabelOutcome outcome = fate == 6 ? LabelOutcome::kDuplicate : LabelOutcome::kApplied;
    ASSERT_EQ(desk.OnAck(testing::LabelAckTo("me", "agent", uid, outcome, 1), now), outcome);
  }
}

// What a restarted desk shows and does: its due Labels, its resends, its recent decisions.
struct Replay {
  std::vector<std::tuple<uint64_t, bool>> due, resends;
  std::vector<std::tuple<uint64_t, int, bool, std::string>> recent;
  size_t pending = 0, unconfirmed = 0;
  std::set<uint64_t> closed;  // remembered as closed: a re-delivered request is ignored

  bool operator==(const Replay& o) const {
    return due == o.due && resends == o.resends && recent == o.recent && pending == o.pending &&
           unconfirmed == o.unconfirmed && closed == o.closed;
  }
};

std::ostream& operator<<(std::ostream& os, const Replay& r) {
  os << "due";
  for (const auto& [uid, ok] : r.due) os << ' ' << uid << (ok ? "+" : "-");
  os << "; resends";
  for (const auto& [uid, ok] : r.resends) os << ' ' << uid << (ok ? "+" : "-");
  os << "; recent";
  for (const auto& [uid, state, ok, note] : r.recent) os << ' ' << uid << '/' << state << '/' << note;
  return os << "; pending " << r.pending << ", unconfirmed " << r.unconfirmed << ", closed "
            << r.closed.size();
}

Replay Observe(LabelDesk& desk, Clock::time_point now, int episodes) {
  Replay r;
  for (const LabelMsg& l : desk.Due(now)) r.due.emplace_back(l.episode_uid, l.success);
  for (const LabelMsg& l : desk.TakeResends(now)) r.resends.emplace_back(l.episode_uid, l.success);
  for (const DecisionEntry* e : desk.Recent())
    r.recent.emplace_back(e->key.second, static_cast<int>(e->state), e->success, e->note);
  r.pending = desk.pending();
  r.unconfirmed = desk.unconfirmed();
  for (uint64_t uid = 0; uid < static_cast<uint64_t>(episodes); ++uid) {
    if (desk.Find(K(uid)) != nullptr) continue;  // queued already: undone ones come back
    desk.OnRequest(Request(uid), now);
    if (desk.Find(K(uid)) == nullptr) r.closed.insert(uid);
  }
  return r;
}

// Opens a desk on `path` and observes it; `warnings` gets what it warned of.
Replay OpenAndObserve(const std::string& path, Clock::time_point now, int episodes,
                      std::string* warnings = nullptr) {
  auto d = LabelDesk::Open(Options(path), now);
  EXPECT_TRUE(d.ok()) << d.message();
  if (!d.ok()) return {};
  if (warnings) {
    warnings->clear();
    for (const auto& w : (*d)->warnings()) *warnings += w + "\n";
  }
  return Observe(**d, now, episodes);
}

void ExpectSameEntries(const std::vector<JournalEntry>& a, const std::vector<JournalEntry>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    SCOPED_TRACE("record " + std::to_string(i));
    EXPECT_EQ(a[i].kind, b[i].kind);
    EXPECT_EQ(a[i].seq, b[i].seq);
    EXPECT_EQ(a[i].agent_id, b[i].agent_id);
    EXPECT_EQ(a[i].episode_uid, b[i].episode_uid);
    EXPECT_EQ(a[i].instr_id, b[i].instr_id);
    EXPECT_EQ(a[i].success, b[i].success);
    EXPECT_EQ(a[i].unix_ms, b[i].unix_ms);
    EXPECT_EQ(a[i].outcome, b[i].outcome);
    EXPECT_EQ(a[i].learner_epoch, b[i].learner_epoch);
    EXPECT_EQ(a[i].compacted, b[i].compacted);
  }
}

// Each open decision's DECIDED record once, and nothing else twice.
void ExpectEachRecordOnce(const std::string& path) {
  auto c = ReadJournal(path);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->damage, "");
  std::map<std::pair<uint64_t, int>, int> n;
  for (const JournalEntry& e : c->entries) ++n[{e.episode_uid, static_cast<int>(e.kind)}];
  for (const auto& [what, count] : n)
    EXPECT_EQ(count, 1) << "episode " << what.first << ", kind " << what.second;
}

constexpr int kEpisodes = 64;

TEST(LabelJournalFormat, ALegacyJournalReplaysAsTheSameRecordsInTheNewFormatAndIsConverted) {
  testing::FastTempDir dir;
  const std::string reference = dir.file("reference.journal"), legacy = dir.file("legacy.journal");
  const Clock::time_point t0 = Clock::now();
  WriteShift(reference, t0, kEpisodes);
  ASSERT_FALSE(HasFatalFailure());
  auto written = ReadJournal(reference);
  ASSERT_TRUE(written.ok()) << written.message();
  ASSERT_EQ(written->damage, "");
  EXPECT_FALSE(written->legacy);
  EXPECT_TRUE(testing::IsRecordLogFile(reference));
  testing::WriteFileBytes(legacy, testing::LegacyJournalBytes(written->entries));

  // The reader takes the first format as it is.
  auto read = ReadJournal(legacy);
  ASSERT_TRUE(read.ok()) << read.message();
  EXPECT_EQ(read->damage, "");
  EXPECT_TRUE(read->legacy);
  EXPECT_EQ(read->good_bytes, std::filesystem::file_size(legacy));
  ExpectSameEntries(read->entries, written->entries);

  // A restart on either replays the same decisions; what fate gave them is what comes back.
  const Clock::time_point t1 = t0 + seconds(10);
  std::string warnings;
  const Replay want = OpenAndObserve(reference, t1, kEpisodes, &warnings);
  EXPECT_EQ(warnings, "");
  const Replay got = OpenAndObserve(legacy, t1, kEpisodes, &warnings);
  EXPECT_EQ(warnings, "");
  EXPECT_EQ(got, want);
  EXPECT_EQ(want.pending, static_cast<size_t>(kEpisodes / 8));      // fate 4
  EXPECT_EQ(want.unconfirmed, static_cast<size_t>(kEpisodes / 8));  // fate 3
  EXPECT_FALSE(want.closed.empty());
  EXPECT_FALSE(want.recent.empty());

  // Converted: a record log holding what the reference was compacted to on the same open.
  EXPECT_TRUE(testing::IsRecordLogFile(legacy));
  EXPECT_FALSE(std::filesystem::exists(JournalWriter::TempPath(legacy)));
  auto after = ReadJournal(legacy), after_ref = ReadJournal(reference);
  ASSERT_TRUE(after.ok() && after_ref.ok());
  EXPECT_EQ(after->damage, "");
  EXPECT_FALSE(after->legacy);
  ExpectSameEntries(after->entries, after_ref->entries);
  // And the converted journal replays the same again.
  const Clock::time_point t2 = t1 + seconds(1);
  EXPECT_EQ(OpenAndObserve(legacy, t2, kEpisodes, &warnings), OpenAndObserve(reference, t2, kEpisodes));
  EXPECT_EQ(warnings, "");
}

// The writer alone: Open(path, good_bytes) on a first-format journal with a torn tail keeps the
// good records, in the record-log format, and appends after them.
TEST(LabelJournalFormat, TheWriterConvertsALegacyJournalWithItsGoodPrefix) {
  testing::FastTempDir dir;
  const std::string reference = dir.file("reference.journal"), legacy = dir.file("legacy.journal");
  WriteShift(reference, Clock::now(), 16);
  ASSERT_FALSE(HasFatalFailure());
  auto written = ReadJournal(reference);
  ASSERT_TRUE(written.ok()) << written.message();
  const std::string bytes = testing::LegacyJournalBytes(written->entries);
  testing::WriteFileBytes(legacy, bytes.substr(0, bytes.size() - 5));  // the last record torn
  auto scan = ReadJournal(legacy);
  ASSERT_TRUE(scan.ok()) << scan.message();
  EXPECT_TRUE(scan->legacy);
  EXPECT_NE(scan->damage.find("truncated"), std::string::npos) << scan->damage;
  ASSERT_EQ(scan->entries.size(), written->entries.size() - 1);

  auto w = JournalWriter::Open(legacy, scan->good_bytes);
  ASSERT_TRUE(w.ok()) << w.message();
  EXPECT_TRUE(testing::IsRecordLogFile(legacy));
  EXPECT_EQ((*w)->size(), std::filesystem::file_size(legacy));
  EXPECT_EQ((*w)->rewrites(), 0u) << "a conversion is not a compaction";
  ASSERT_TRUE((*w)->Append(written->entries.back()).ok());
  EXPECT_EQ((*w)->size(), std::filesystem::file_size(legacy));
  auto c = ReadJournal(legacy);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c->damage, "");
  EXPECT_FALSE(c->legacy);
  ExpectSameEntries(c->entries, written->entries);
  // The same records as the writer wrote them itself: the same bytes.
  EXPECT_EQ(c->good_bytes, written->good_bytes);
  // Nothing to cut any more: CutTail at its length leaves the file as it is.
  const auto mtime = std::filesystem::last_write_time(legacy);
  ASSERT_TRUE((*w)->CutTail((*w)->size()).ok());
  EXPECT_EQ(std::filesystem::last_write_time(legacy), mtime);
}

// The process's peak resident set since the last ResetPeakRss, in KiB (-1 where Linux has no
// clear_refs).
long PeakRssKiB() {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}
bool ResetPeakRss() { return static_cast<bool>(std::ofstream("/proc/self/clear_refs") << "5"); }

// A long journal (300,000 records, some 17 MB) in either format is scanned, and converted by the
// writer, in memory bounded by a record and a read chunk, not the file: RecordLog::Open would read
// every record into a vector, so the writer opens its RecordLog only on a new, empty file.
TEST(LabelJournalFormat, ScanningAndConvertingALongJournalStaysBoundedInMemory) {
  testing::FastTempDir dir;
  for (bool legacy : {false, true}) {
    SCOPED_TRACE(legacy ? "first format" : "record log");
    const std::string path = dir.file(legacy ? "legacy.journal" : "log.journal");
    constexpr int kRecords = 300000;
    {
      std::ofstream out(path, std::ios::binary);
      if (!legacy) out << testing::kLogHeader;
      JournalEntry e;
      e.agent_id = "agent";
      e.instr_id = "agent_123456";
      e.unix_ms = 1765000000000;
      for (int i = 0; i < kRecords; ++i) {
        e.kind = i % 2 == 0 ? JournalEntry::Kind::kDecided : JournalEntry::Kind::kSent;
        e.seq = static_cast<uint64_t>(i + 1);
        e.episode_uid = static_cast<uint64_t>(i / 2);
        const std::string body = testing::RecordBody(e);
        out << (legacy ? testing::LegacyFrame(body) : testing::LogFrame(body));
      }
    }
    const auto bytes = static_cast<long>(std::filesystem::file_size(path));
    if (!ResetPeakRss()) GTEST_SKIP() << "no /proc/self/clear_refs";
    const long base = PeakRssKiB();
    uint64_t seen = 0;
    auto scan = ScanJournal(path, [&](const JournalEntry&) { ++seen; });
    const long scanned = PeakRssKiB();
    ASSERT_TRUE(scan.ok()) << scan.message();
    EXPECT_EQ(scan->damage, "");
    EXPECT_EQ(seen, static_cast<uint64_t>(kRecords));
    ASSERT_TRUE(ResetPeakRss());
    const long base2 = PeakRssKiB();
    {
      auto w = JournalWriter::Open(path, scan->good_bytes);
      ASSERT_TRUE(w.ok()) << w.message();
    }
    const long converted = PeakRssKiB();
    EXPECT_TRUE(testing::IsRecordLogFile(path));
    RecordProperty(legacy ? "legacy_file_kib" : "log_file_kib", static_cast<int>(bytes / 1024));
    RecordProperty(legacy ? "legacy_scan_peak_growth_kib" : "log_scan_peak_growth_kib",
                   static_cast<int>(scanned - base));
    RecordProperty(legacy ? "legacy_convert_peak_growth_kib" : "log_rewrite_peak_growth_kib",
                   static_cast<int>(converted - base2));
    // A tenth of the file is far more than a chunk and a record, far less than the file.
    EXPECT_LT((scanned - base) * 1024, bytes / 10) << scanned << " - " << base << " KiB";
    EXPECT_LT((converted - base2) * 1024, bytes / 10) << converted << " - " << base2 << " KiB";
    if (legacy) continue;
    // What reading it through RecordLog::Open would have cost (for the record; not the journal's way).
    ASSERT_TRUE(ResetPeakRss());
    const long base3 = PeakRssKiB();
    {
      std::vector<LogRecord> all;
      auto log = RecordLog::Open(path, &all);
      ASSERT_TRUE(log.ok()) << log.message();
      EXPECT_EQ(all.size(), static_cast<size_t>(kRecords));
    }
    RecordProperty("record_log_open_peak_growth_kib", static_cast<int>(PeakRssKiB() - base3));
  }
}

using testing::CrashPoint;
using testing::InChild;

// The conversion on open, killed at each step: by the desk's compaction (a journal with finished
// decisions to drop), or by the writer's CutTail (a journal with only open decisions, which the
// desk keeps as it is: the same conversion, driven here by hand to stop it between its steps).
TEST(LabelJournalFormat, AConversionKilledAtAnyStepLosesNothingAndDoublesNothing) {
  for (const CrashPoint& p : testing::kRewriteCrashPoints) {
    for (bool by_desk : {true, false}) {
      SCOPED_TRACE(std::string(p.name) + (by_desk ? ", compaction on open" : ", CutTail"));
      testing::FastTempDir dir;
      const std::string reference = dir.file("reference.journal"), legacy = dir.file("legacy.journal");
      const Clock::time_point t0 = Clock::now();
      WriteShift(reference, t0, kEpisodes, /*open_only=*/!by_desk);
      ASSERT_FALSE(HasFatalFailure());
      auto written = ReadJournal(reference);
      ASSERT_TRUE(written.ok()) << written.message();
      const std::string legacy_bytes = testing::LegacyJournalBytes(written->entries);
      testing::WriteFileBytes(legacy, legacy_bytes);
      const Clock::time_point t1 = t0 + seconds(10);
      const Replay want = OpenAndObserve(reference, t1, kEpisodes);

      const int code = InChild([&] {
        const RewriteHook hook = [&](RewriteStep step, const std::string& temp) {
          if (step != p.step) return;
          if (p.torn) std::filesystem::resize_file(temp, std::filesystem::file_size(temp) / 2);
          ::_exit(0);
        };
        if (by_desk) {
          DeskOptions o = Options(legacy);
          o.rewrite_hook = hook;
          auto desk = LabelDesk::Open(o, t1);
          ::_exit(desk.ok() ? 3 : 4);
        }
        auto w = JournalWriter::Lock(legacy);
        if (!w.ok()) ::_exit(4);
        auto scan = ScanJournal(legacy, [](const JournalEntry&) {});
        if (!scan.ok()) ::_exit(4);
        ::_exit((*w)->CutTail(scan->good_bytes, hook).ok() ? 3 : 4);
      });
      ASSERT_EQ(code, 0) << "the child did not die at the crash point (3: never reached, 4: failed)";
      const bool before_rename = p.step == RewriteStep::kWritten || p.step == RewriteStep::kSynced;
      EXPECT_EQ(std::filesystem::exists(JournalWriter::TempPath(legacy)), before_rename);
      EXPECT_EQ(testing::IsRecordLogFile(legacy), !before_rename);
      if (before_rename) {
        EXPECT_EQ(std::filesystem::file_size(legacy), legacy_bytes.size()) << "the old journal untouched";
      }

      std::string warnings;
      const Replay got = OpenAndObserve(legacy, t1, kEpisodes, &warnings);
      EXPECT_EQ(got, want);
      EXPECT_EQ(warnings.find("damaged") != std::string::npos, false) << warnings;
      EXPECT_EQ(warnings.find("unfinished compaction") != std::string::npos, before_rename) << warnings;
      EXPECT_TRUE(testing::IsRecordLogFile(legacy));
      EXPECT_FALSE(std::filesystem::exists(JournalWriter::TempPath(legacy)));
      ExpectEachRecordOnce(legacy);
      // Once converted, a further restart replays the same again.
      EXPECT_EQ(OpenAndObserve(legacy, t1 + seconds(1), kEpisodes, &warnings),
                OpenAndObserve(reference, t1 + seconds(1), kEpisodes));
      EXPECT_EQ(warnings, "");
    }
  }
}

}  // namespace
}  // namespace atena::console
