// The record log recovers exactly the whole-record prefix of whatever a crash leaves (a cut at any
// byte, a flipped bit, a kill -9 between appends, a failed write), refuses files that are not
// record logs without touching them, and replaces itself atomically.
#include "common/core/record_log.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <thread>

#include "tests/support/test_util.h"

namespace atena {
namespace {

namespace fs = std::filesystem;

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

std::unique_ptr<RecordLog> MustOpen(const std::string& path, std::vector<LogRecord>* existing = nullptr,
                                    LogOpenReport* report = nullptr) {
  auto log = RecordLog::Open(path, existing, report);
  EXPECT_TRUE(log.ok()) << log.status().ToString();
  return log.ok() ? std::move(log).value() : nullptr;
}

void ExpectSame(const std::vector<LogRecord>& got, const std::vector<LogRecord>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].type, want[i].type) << "record " << i;
    EXPECT_TRUE(got[i].payload == want[i].payload) << "record " << i << " payload differs";
  }
}

// The header and frame sizes of the documented format.
constexpr uint64_t kHeader = 9;
uint64_t Framed(size_t payload) { return 4 + 1 + payload + 8; }

TEST(RecordLog, RoundTripsManyRecordsIncludingEmptyAndOneMiB) {
  testing::TempDir dir;
  const std::string path = dir.file("wal.log");
  std::mt19937 rng(7);
  std::vector<LogRecord> want;
  want.push_back({0, ""});
  want.push_back({255, std::string(1 << 20, '\0')});
  for (size_t i = 0; i < want[1].payload.size(); ++i) want[1].payload[i] = static_cast<char>(rng());
  for (int i = 0; i < 500; ++i) {
    LogRecord r{static_cast<uint8_t>(rng()), std::string(rng() % 3000, '\0')};
    for (char& c : r.payload) c = static_cast<char>(rng());
    want.push_back(std::move(r));
  }
  want.push_back({9, ""});
  uint64_t expected_size = kHeader;
  {
    auto log = MustOpen(path);
    ASSERT_TRUE(log);
    EXPECT_EQ(log->records(), 0);
    EXPECT_EQ(log->size_bytes(), kHeader);
    for (const auto& r : want) {
      ASSERT_TRUE(log->Append(r.type, r.payload).ok());
      expected_size += Framed(r.payload.size());
    }
    ASSERT_TRUE(log->Sync().ok());
    EXPECT_EQ(log->records(), static_cast<long>(want.size()));
    EXPECT_EQ(log->size_bytes(), expected_size);
    EXPECT_EQ(fs::file_size(path), expected_size);
  }
  std::vector<LogRecord> got;
  LogOpenReport rep;
  auto log = MustOpen(path, &got, &rep);
  ASSERT_TRUE(log);
  ExpectSame(got, want);
  EXPECT_EQ(rep.records, static_cast<long>(want.size()));
  EXPECT_EQ(rep.torn_bytes, 0u);
  EXPECT_EQ(rep.detail, "");
  EXPECT_EQ(log->size_bytes(), expected_size);
}

TEST(RecordLog, ReopenAppendsAfterExistingRecords) {
  testing::TempDir dir;
  const std::string path = dir.file("outbox.log");
  std::vector<LogRecord> want = {{1, "a"}, {2, "bb"}, {3, "ccc"}};
  {
    auto log = MustOpen(path);
    ASSERT_TRUE(log);
    for (const auto& r : want) ASSERT_TRUE(log->Append(r.type, r.payload).ok());
  }  // no Sync: the kernel still has it, and a process exit loses nothing
  {
    LogOpenReport rep;
    auto log = MustOpen(path, nullptr, &rep);  // count only
    ASSERT_TRUE(log);
    EXPECT_EQ(rep.records, 3);
    EXPECT_EQ(log->records(), 3);
    ASSERT_TRUE(log->Append(4, "dddd").ok());
    ASSERT_TRUE(log->Append(5, "").ok());
    ASSERT_TRUE(log->Sync().ok());
    want.push_back({4, "dddd"});
    want.push_back({5, ""});
  }
  std::vector<LogRecord> got;
  ASSERT_TRUE(MustOpen(path, &got));
  ExpectSame(got, want);
}

TEST(RecordLog, CutAtEveryByteRecoversExactlyTheWholeRecordPrefix) {
  testing::TempDir dir;
  const std::string full_path = dir.file("full.log");
  const std::vector<LogRecord> recs = {{1, ""}, {2, "hello"}, {3, std::string(40, 'z')}};
  {
    auto log = MustOpen(full_path);
    ASSERT_TRUE(log);
    for (const auto& r : recs) ASSERT_TRUE(log->Append(r.type, r.payload).ok());
  }
  const std::string full = ReadBytes(full_path);
  std::vector<uint64_t> ends = {kHeader};
  for (const auto& r : recs) ends.push_back(ends.back() + Framed(r.payload.size()));
  ASSERT_EQ(full.size(), ends.back());

  const std::string path = dir.file("cut.log");
  for (size_t cut = 0; cut <= full.size(); ++cut) {
    SCOPED_TRACE("cut at " + std::to_string(cut));
    WriteBytes(path, full.substr(0, cut));
    std::vector<LogRecord> got;
    LogOpenReport rep;
    auto log = RecordLog::Open(path, &got, &rep);
    if (cut < kHeader) {
      // Creation is atomic, so a short header is never ours: refused, untouched.
      EXPECT_EQ(log.code(), StatusCode::kCorruption);
      EXPECT_EQ(ReadBytes(path), full.substr(0, cut));
      continue;
    }
    ASSERT_TRUE(log.ok()) << log.status().ToString();
    size_t whole = 0;
    while (whole < recs.size() && ends[whole + 1] <= cut) ++whole;
    ExpectSame(got, std::vector<LogRecord>(recs.begin(), recs.begin() + whole));
    EXPECT_EQ(rep.records, static_cast<long>(whole));
    EXPECT_EQ(rep.torn_bytes, cut - ends[whole]);
    EXPECT_EQ(rep.detail.empty(), cut == ends[whole]) << rep.detail;
    EXPECT_EQ(fs::file_size(path), ends[whole]);
    EXPECT_EQ((*log)->size_bytes(), ends[whole]);
    // Appends follow the prefix, not the cut-off garbage.
    ASSERT_TRUE((*log)->Append(7, "next").ok());
    log = Status::Internal("closed");
    std::vector<LogRecord> again;
    LogOpenReport rep2;
    ASSERT_TRUE(MustOpen(path, &again, &rep2));
    ASSERT_EQ(again.size(), whole + 1);
    EXPECT_EQ(again.back().payload, "next");
    EXPECT_EQ(rep2.torn_bytes, 0u);
  }
}

TEST(RecordLog, FlippedBitInTheLastRecordCutsItAndOnlyIt) {
  testing::TempDir dir;
  const std::string full_path = dir.file("full.log");
  const std::vector<LogRecord> recs = {{1, "first"}, {2, "second"}, {3, std::string(45, 'q')}};
  {
    auto log = MustOpen(full_path);
    ASSERT_TRUE(log);
    for (const auto& r : recs) ASSERT_TRUE(log->Append(r.type, r.payload).ok());
  }
  const std::string full = ReadBytes(full_path);
  const uint64_t last_start = kHeader + Framed(5) + Framed(6);
  ASSERT_EQ(full.size(), last_start + Framed(45));
  const std::string path = dir.file("flipped.log");
  for (size_t byte = last_start; byte < full.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      SCOPED_TRACE("byte " + std::to_string(byte) + " bit " + std::to_string(bit));
      std::string bad = full;
      bad[byte] = static_cast<char>(bad[byte] ^ (1 << bit));
      WriteBytes(path, bad);
      std::vector<LogRecord> got;
      LogOpenReport rep;
      ASSERT_TRUE(MustOpen(path, &got, &rep));
      ExpectSame(got, {recs[0], recs[1]});
      EXPECT_EQ(rep.torn_bytes, full.size() - last_start);
      EXPECT_NE(rep.detail.find("byte " + std::to_string(last_start)), std::string::npos) << rep.detail;
      EXPECT_EQ(fs::file_size(path), last_start);
    }
  }
  // A damaged middle record ends the prefix there: what follows cannot be trusted to be framed.
  std::string bad = full;
  bad[kHeader + Framed(5) + 6] ^= 0x10;
  WriteBytes(path, bad);
  std::vector<LogRecord> got;
  LogOpenReport rep;
  ASSERT_TRUE(MustOpen(path, &got, &rep));
  ExpectSame(got, {recs[0]});
  EXPECT_EQ(rep.torn_bytes, full.size() - kHeader - Framed(5));
  EXPECT_NE(rep.detail.find("checksum mismatch"), std::string::npos) << rep.detail;
}

TEST(RecordLog, ForeignFilesAreRefusedWithCorruptionAndLeftByteIdentical) {
  testing::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> foreign = {
      {"state.json", "{\"learner_id\": \"l-1\", \"epoch\": 3, \"version\": 41}\n"},
      {"empty", ""},
      {"short", "ATENA"},
      {"future.log", std::string("ATENALOG\x02", 9) + std::string(20, '\x01')},
      {"magic_flip.log", std::string("ATENALOF\x01", 9)},
  };
  for (const auto& [name, bytes] : foreign) {
    SCOPED_TRACE(name);
    const std::string path = dir.file(name);
    WriteBytes(path, bytes);
    LogOpenReport rep;
    std::vector<LogRecord> got;
    auto log = RecordLog::Open(path, &got, &rep);
    EXPECT_EQ(log.code(), StatusCode::kCorruption) << log.status().ToString();
    if (!log.ok()) {
      EXPECT_NE(log.message().find(path), std::string::npos) << log.message();
    }
    EXPECT_EQ(ReadBytes(path), bytes);
    EXPECT_TRUE(got.empty());
  }
}

TEST(RecordLog, MissingDirectoryAndSecondWriterAreRefusedByName) {
  testing::TempDir dir;
  const std::string missing = dir.file("no/such/dir/wal.log");
  auto r = RecordLog::Open(missing, nullptr);
  EXPECT_EQ(r.code(), StatusCode::kNotFound);
  EXPECT_NE(r.message().find(missing), std::string::npos) << r.message();

  const std::string path = dir.file("wal.log");
  auto first = MustOpen(path);
  ASSERT_TRUE(first);
  ASSERT_TRUE(first->Append(1, "x").ok());
  auto second = RecordLog::Open(path, nullptr);
  EXPECT_EQ(second.code(), StatusCode::kFailedPrecondition) << second.status().ToString();
  first.reset();
  LogOpenReport rep;
  EXPECT_TRUE(MustOpen(path, nullptr, &rep));
  EXPECT_EQ(rep.records, 1);
}

TEST(RecordLog, PayloadOverTheLimitIsRefusedAndNothingIsWritten) {
  testing::TempDir dir;
  const std::string path = dir.file("wal.log");
  auto log = MustOpen(path);
  ASSERT_TRUE(log);
  // Untouched anonymous pages: a valid 256 MiB + 1 range that costs no memory.
  const size_t n = kMaxLogPayload + 1;
  void* p = ::mmap(nullptr, n, PROT_READ, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  ASSERT_NE(p, MAP_FAILED);
  Status st = log->Append(1, std::string_view(static_cast<const char*>(p), n));
  ::munmap(p, n);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(log->size_bytes(), kHeader);
  EXPECT_EQ(fs::file_size(path), kHeader);
  EXPECT_TRUE(log->Append(1, "fits").ok());
  EXPECT_EQ(log->records(), 1);
}

// Runs `body` in a child whose file-size limit is `limit` bytes (writes past it fail with EFBIG,
// after a short write), and returns the child's exit code.
int RunWithFileSizeLimit(uint64_t limit, const std::function<int()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    struct rlimit rl = {limit, limit};
    if (::setrlimit(RLIMIT_FSIZE, &rl) != 0) ::_exit(100);
    ::_exit(body());
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 200 + WTERMSIG(status);
}

TEST(RecordLog, FailedAppendIsCutBackToTheLastWholeRecordAndTheLogStaysUsable) {
  testing::TempDir dir;
  const std::string path = dir.file("wal.log");
  const std::string body(87, 'b');  // framed: 100 bytes
  // Two records fit, the third is written halfway (50 bytes) and then refused.
  const uint64_t limit = kHeader + 2 * Framed(87) + 50;
  const int rc = RunWithFileSizeLimit(limit, [&]() {
    auto log = RecordLog::Open(path, nullptr);
    if (!log.ok()) return 1;
    if (!(*log)->Append(1, body).ok() || !(*log)->Append(2, body).ok()) return 2;
    Status st = (*log)->Append(3, body);
    if (st.code() != StatusCode::kIoError || st.message().find(path) == std::string::npos) return 3;
    if ((*log)->size_bytes() != kHeader + 2 * Framed(87) || (*log)->records() != 2) return 4;
    if (fs::file_size(path) != kHeader + 2 * Framed(87)) return 5;
    if (!(*log)->Append(4, "").ok() || !(*log)->Sync().ok()) return 6;  // 13 bytes still fit
    return 0;
  });
  ASSERT_EQ(rc, 0);
  std::vector<LogRecord> got;
  LogOpenReport rep;
  ASSERT_TRUE(MustOpen(path, &got, &rep));
  ExpectSame(got, {{1, body}, {2, body}, {4, ""}});
  EXPECT_EQ(rep.torn_bytes, 0u);  // the half-written record did not stay behind
}

TEST(RecordLog, RewriteReplacesTheLogAndAppendContinuesOnTheNewFile) {
  testing::TempDir dir;
  const std::string path = dir.file("wal.log");
  auto log = MustOpen(path);
  ASSERT_TRUE(log);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(log->Append(1, "old" + std::to_string(i)).ok());
  const std::vector<LogRecord> kept = {{2, "pending-a"}, {3, std::string(3 << 20, 'k')}};
  ASSERT_TRUE(log->Rewrite(kept).ok());
  EXPECT_EQ(log->records(), 2);
  EXPECT_EQ(log->size_bytes(), fs::file_size(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  ASSERT_TRUE(log->Append(4, "after").ok());
  ASSERT_TRUE(log->Sync().ok());
  // The lock moved with the file: no second writer between the rename and now.
  EXPECT_EQ(RecordLog::Open(path, nullptr).code(), StatusCode::kFailedPrecondition);
  log.reset();
  std::vector<LogRecord> got;
  auto again = MustOpen(path, &got);
  ASSERT_TRUE(again);
  ExpectSame(got, {kept[0], kept[1], {4, "after"}});
  ASSERT_TRUE(again->Rewrite({}).ok());
  EXPECT_EQ(fs::file_size(path), kHeader);
}

TEST(RecordLog, RewriteThatNeverRenamedLeavesTheOldLogWhole) {
  testing::TempDir dir;
  const std::string path = dir.file("wal.log");
  const std::vector<LogRecord> old = {{1, "one"}, {2, "two"}};
  {
    auto log = MustOpen(path);
    ASSERT_TRUE(log);
    for (const auto& r : old) ASSERT_TRUE(log->Append(r.type, r.payload).ok());
  }
  // A crash mid-rewrite (garbage temp) and one after the temp's fsync but before the rename (a
  // whole, valid temp log): either way the path still names the old log.
  const std::string whole_tmp = dir.file("other.log");
  {
    auto other = MustOpen(whole_tmp);
    ASSERT_TRUE(other);
    ASSERT_TRUE(other->Append(9, "never renamed").ok());
  }
  for (const std::string& tmp_bytes : {std::string("ATENALOG\x01\x05\x00", 11), ReadBytes(whole_tmp)}) {
    WriteBytes(path + ".tmp", tmp_bytes);
    std::vector<LogRecord> got;
    LogOpenReport rep;
    ASSERT_TRUE(MustOpen(path, &got, &rep));
    ExpectSame(got, old);
    EXPECT_EQ(rep.torn_bytes, 0u);
    EXPECT_FALSE(fs::exists(path + ".tmp"));
  }
  // A Rewrite whose temp write fails (file-size limit) reports it, removes its temp, and leaves the
  // old log in place and appendable.
  const uint64_t old_size = fs::file_size(path);
  const int rc = RunWithFileSizeLimit(old_size + 100, [&]() {
    auto log = RecordLog::Open(path, nullptr);
    if (!log.ok()) return 1;
    Status st = (*log)->Rewrite({{5, std::string(500, 'n')}});
    if (st.code() != StatusCode::kIoError) return 2;
    if (fs::exists(path + ".tmp")) return 3;
    if ((*log)->records() != 2 || (*log)->size_bytes() != old_size) return 4;
    return (*log)->Append(6, "still").ok() ? 0 : 5;
  });
  ASSERT_EQ(rc, 0);
  std::vector<LogRecord> got;
  ASSERT_TRUE(MustOpen(path, &got));
  ExpectSame(got, {old[0], old[1], {6, "still"}});
}

// The payload of record i in the kill test: its index, then bytes derived from it, of a size that
// varies up to ~60 KB so that kills land inside large writes too.
std::string KillPayload(uint64_t i) {
  std::string p(8 + (i * 7919) % 60000, static_cast<char>(i & 0xff));
  std::memcpy(p.data(), &i, 8);
  return p;
}

TEST(RecordLog, SigkillInATightAppendSyncLoopKeepsEverySyncedRecord) {
  testing::TempDir dir;
  const std::string path = dir.file("wal.log");
  for (int round = 0; round < 3; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(fds[0]);
      auto log = RecordLog::Open(path, nullptr);
      if (!log.ok()) ::_exit(2);
      for (uint64_t i = static_cast<uint64_t>((*log)->records());; ++i) {
        if (!(*log)->Append(1, KillPayload(i)).ok() || !(*log)->Sync().ok()) ::_exit(3);
        const uint64_t synced = i + 1;
        if (::write(fds[1], &synced, sizeof synced) != sizeof synced) ::_exit(4);
      }
    }
    ::close(fds[1]);
    uint64_t last = 0, v = 0;
    // At least a few syncs, then ~50 ms more of the loop, then kill -9 wherever it is.
    for (int k = 0; k < 5 && ::read(fds[0], &v, sizeof v) == sizeof v; ++k) last = v;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "child ended on its own, exit code " << (WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    while (::read(fds[0], &v, sizeof v) == sizeof v) last = v;
    ::close(fds[0]);
    ASSERT_GT(last, 0u);

    std::vector<LogRecord> got;
    LogOpenReport rep;
    ASSERT_TRUE(MustOpen(path, &got, &rep));
    EXPECT_GE(got.size(), last);
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(got[i].type, 1) << "record " << i;
      ASSERT_TRUE(got[i].payload == KillPayload(i)) << "record " << i;
    }
    std::printf("[ round %d ] synced %llu, recovered %zu, torn bytes %llu %s\n", round,
                static_cast<unsigned long long>(last), got.size(),
                static_cast<unsigned long long>(rep.torn_bytes), rep.detail.c_str());
  }
}

}  // namespace
}  // namespace atena
