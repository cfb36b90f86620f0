#include "oracle_console/journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <string_view>
#include <utility>

#include "common/core/hash.h"
#include "oracle_console/journal_legacy.h"
#include "proto/journal.pb.h"

namespace atena::console {

namespace {

using journal_internal::Frame;
using journal_internal::kMaxRecordBytes;

// The record-log format, as common/core/record_log.h's file comment states it: RecordLog::Open
// locks, creates and repairs a file, and a reader must do none of that, so the scan parses it here.
constexpr char kLogMagic[8] = {'A', 'T', 'E', 'N', 'A', 'L', 'O', 'G'};
constexpr unsigned char kLogVersion = 1;
constexpr size_t kLogHeaderBytes = sizeof(kLogMagic) + 1;
constexpr size_t kLogFrameHead = 5;  // u32 length, u8 type
constexpr size_t kLogFrameTail = 8;  // u64 checksum

std::string ErrnoText(int err) { return std::strerror(err); }

// An OS call's failure: NotFound for a missing file or directory, else IoError.
Status OsFailure(const std::string& what, int err) {
  const std::string m = what + ": " + ErrnoText(err);
  return err == ENOENT ? Status::NotFound(m) : Status::IoError(m);
}

uint64_t LoadLe(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// One record-log frame at data[0, n): u32 length, u8 type, payload, u64 checksum over both.
Frame ParseLogFrame(const unsigned char* data, size_t n) {
  Frame out;
  if (n < kLogFrameHead) {
    out.what = Frame::kNeedMore;
    out.why =
        "truncated record header (" + std::to_string(n) + " of " + std::to_string(kLogFrameHead) + " bytes)";
    return out;
  }
  const uint64_t len = LoadLe(data, 4);
  if (len > kMaxRecordBytes) {
    out.why = "absurd record length " + std::to_string(len);
    return out;
  }
  const size_t left = n - kLogFrameHead;
  if (left < len) {
    out.what = Frame::kNeedMore;
    out.why = "truncated record (" + std::to_string(len) + " bytes announced, " + std::to_string(left) +
              " present)";
    return out;
  }
  if (left - len < kLogFrameTail) {
    out.what = Frame::kNeedMore;
    out.why = "truncated checksum";
    return out;
  }
  const unsigned char* body = data + kLogFrameHead;
  if (LoadLe(body + len, 8) != Checksum64(body, len, Checksum64(data, kLogFrameHead))) {
    out.why = "checksum mismatch";
    return out;
  }
  if (data[4] != kJournalRecordType) {
    out.why = "unknown record type " + std::to_string(data[4]);
    return out;
  }
  out.what = Frame::kRecord;
  out.consumed = kLogFrameHead + len + kLogFrameTail;
  out.body = body;
  out.body_len = static_cast<size_t>(len);
  return out;
}

JournalEntry FromRecord(const proto::JournalRecord& rec) {
  JournalEntry e;
  e.kind = static_cast<JournalEntry::Kind>(rec.kind());
  e.seq = rec.seq();
  e.agent_id = rec.agent_id();
  e.episode_uid = rec.episode_uid();
  e.instr_id = rec.instr_id();
  e.success = rec.success();
  e.unix_ms = rec.unix_ms();
  e.outcome = rec.outcome();
  e.learner_epoch = rec.learner_epoch();
  e.compacted = rec.compacted();
  return e;
}

// A frame's bytes as a record; false (and why) when they are not one.
bool Decode(const unsigned char* body, size_t len, JournalEntry* e, std::string* why) {
  proto::JournalRecord rec;
  if (!rec.ParseFromArray(body, static_cast<int>(len))) {
    *why = "unparsable record";
    return false;
  }
  const int kind = static_cast<int>(rec.kind());
  if (kind < proto::JOURNAL_DECIDED || kind > proto::JOURNAL_CANCELLED) {
    *why = "unknown record kind " + std::to_string(kind);
    return false;
  }
  *e = FromRecord(rec);
  return true;
}

// A record's bytes (a record-log payload).
Result<std::string> Encode(const JournalEntry& e) {
  proto::JournalRecord rec;
  rec.set_kind(static_cast<proto::JournalKind>(e.kind));
  rec.set_seq(e.seq);
  rec.set_agent_id(e.agent_id);
  rec.set_episode_uid(e.episode_uid);
  rec.set_instr_id(e.instr_id);
  rec.set_success(e.success);
  rec.set_unix_ms(e.unix_ms);
  rec.set_outcome(e.outcome);
  rec.set_learner_epoch(e.learner_epoch);
  rec.set_compacted(e.compacted);
  std::string body;
  if (!rec.SerializeToString(&body)) return Status::Internal("cannot serialize record");
  if (body.size() > kMaxRecordBytes)
    return Status::InvalidArgument("record of " + std::to_string(body.size()) + " bytes is too long");
  return body;
}

std::string DirOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Closes a descriptor on every way out.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// The scan of either format: each good record with its bytes and where its frame ends.
using RecordVisitor = std::function<void(const JournalEntry&, std::string_view body, uint64_t end)>;
using FrameParser = Frame (*)(const unsigned char* data, size_t n);

class Scanner {
 public:
  Scanner(const std::string& path, int fd) : path_(path), fd_(fd) {}

  Result<JournalScan> Run(const RecordVisitor& visit) {
    ATENA_ASSIGN_OR_RETURN(const FrameParser parse, Format());
    while (why_.empty()) {
      const auto* data = reinterpret_cast<const unsigned char*>(buf_.data()) + pos_;
      const size_t n = buf_.size() - pos_;
      if (n == 0 && eof_) break;
      Frame f;
      if (n == 0)
        f.what = Frame::kNeedMore;
      else
        f = parse(data, n);
      if (f.what == Frame::kRecord) {
        JournalEntry e;
        if (!Decode(f.body, f.body_len, &e, &why_)) break;
        pos_ += f.consumed;
        out_.good_bytes += f.consumed;
        ++out_.records;
        visit(e, std::string_view(reinterpret_cast<const char*>(f.body), f.body_len), out_.good_bytes);
        continue;
      }
      if (f.what == Frame::kBad || eof_) {
        why_ = f.why;
        break;
      }
      ATENA_RETURN_IF_ERROR(Fill());
    }
    return Report();
  }

 private:
  // Reads the next chunk onto what is not parsed yet (the buffer stays at most one record and a
  // chunk long).
  Status Fill() {
    buf_.erase(0, pos_);
    pos_ = 0;
    char chunk[1 << 16];
    for (;;) {
      const ssize_t got = ::read(fd_, chunk, sizeof chunk);
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) return OsFailure("journal " + path_ + ": read failed", errno);
      if (got == 0)
        eof_ = true;
      else
        buf_.append(chunk, static_cast<size_t>(got));
      return Status::Ok();
    }
  }

  // A record log starts with its magic; anything else is the first format.
  Result<FrameParser> Format() {
    while (!eof_ && buf_.size() < kLogHeaderBytes) ATENA_RETURN_IF_ERROR(Fill());
    if (buf_.size() < sizeof(kLogMagic) || std::memcmp(buf_.data(), kLogMagic, sizeof(kLogMagic)) != 0) {
      out_.legacy = !buf_.empty();
      return journal_internal::ParseLegacyFrame;
    }
    if (buf_.size() < kLogHeaderBytes) {
      why_ = "truncated record-log header";
    } else if (static_cast<unsigned char>(buf_[sizeof(kLogMagic)]) != kLogVersion) {
      return Status::Corruption("journal " + path_ + ": record log format version " +
                                std::to_string(static_cast<unsigned char>(buf_[sizeof(kLogMagic)])) +
                                ", this build reads " + std::to_string(kLogVersion));
    } else {
      pos_ = kLogHeaderBytes;
      out_.good_bytes = kLogHeaderBytes;
    }
    return ParseLogFrame;
  }

  JournalScan Report() {
    // What lies beyond the damage is not read: its length is the file's size minus the good prefix.
    struct stat st;
    const uint64_t size = ::fstat(fd_, &st) == 0 ? static_cast<uint64_t>(st.st_size) : out_.good_bytes;
    if (!why_.empty()) {
      out_.damage = "journal " + path_ + ": record " + std::to_string(out_.records + 1) + " at byte offset " +
                    std::to_string(out_.good_bytes) + ": " + why_ + "; the " +
                    std::to_string(size - std::min(size, out_.good_bytes)) +
                    " bytes from there on are ignored, the " + std::to_string(out_.records) +
                    " records before it kept";
    }
    return out_;
  }

  const std::string& path_;
  const int fd_;
  std::string buf_;  // unparsed bytes; buf_[pos_] is at file offset out_.good_bytes
  size_t pos_ = 0;   // parsed prefix of buf_
  bool eof_ = false;
  std::string why_;  // the damage found, if any
  JournalScan out_;
};

Result<JournalScan> ScanRecords(const std::string& path, const RecordVisitor& visit) {
  Fd fd{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (fd.fd < 0) {
    const int err = errno;
    if (err == ENOENT) return JournalScan{};
    return OsFailure("journal " + path + ": cannot open for reading", err);
  }
  return Scanner(path, fd.fd).Run(visit);
}

}  // namespace

Result<JournalScan> ScanJournal(const std::string& path,
                                const std::function<void(const JournalEntry&)>& visit) {
  return ScanRecords(path, [&](const JournalEntry& e, std::string_view, uint64_t) { visit(e); });
}

Result<JournalContents> ReadJournal(const std::string& path) {
  JournalContents out;
  ATENA_ASSIGN_OR_RETURN(const JournalScan scan,
                         ScanJournal(path, [&](const JournalEntry& e) { out.entries.push_back(e); }));
  out.good_bytes = scan.good_bytes;
  out.damage = scan.damage;
  out.legacy = scan.legacy;
  return out;
}

Result<std::unique_ptr<JournalWriter>> JournalWriter::Lock(const std::string& path) {
  // A rewrite by the holder can replace the file between our open and our lock: the lock we get
  // then is on a file that is no longer the journal, and we look again.
  for (int attempt = 0; attempt < 5; ++attempt) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) return OsFailure("journal " + path + ": cannot open for appending", errno);
    std::unique_ptr<JournalWriter> w(new JournalWriter());
    w->lock_fd_ = fd;
    w->path_ = path;
    int rc;
    do rc = ::flock(fd, LOCK_EX | LOCK_NB);
    while (rc != 0 && errno == EINTR);
    if (rc != 0) {
      if (errno == EWOULDBLOCK)
        return Status::FailedPrecondition("journal " + path +
                                          ": in use by another process (a second labeler with the same id?)");
      return OsFailure("journal " + path + ": cannot lock", errno);
    }
    struct stat held, named;
    if (::fstat(fd, &held) != 0) return OsFailure("journal " + path + ": fstat failed", errno);
    if (::stat(path.c_str(), &named) != 0 || named.st_ino != held.st_ino || named.st_dev != held.st_dev)
      continue;  // replaced (or removed) meanwhile
    w->size_ = static_cast<uint64_t>(held.st_size);
    // Ours now: a new file a rewrite left beside it did not become the journal (it is renamed
    // only once complete), so the journal itself is whole and the leftover goes.
    const std::string temp = TempPath(path);
    if (::unlink(temp.c_str()) == 0)
      w->removed_temp_ = true;
    else if (errno != ENOENT)
      return OsFailure("journal " + path + ": cannot remove the leftover " + temp, errno);
    return w;
  }
  return Status::FailedPrecondition("journal " + path +
                                    ": replaced by another process while being locked (in use?)");
}

Result<std::unique_ptr<JournalWriter>> JournalWriter::Open(const std::string& path, uint64_t good_bytes) {
  ATENA_ASSIGN_OR_RETURN(std::unique_ptr<JournalWriter> w, Lock(path));
  ATENA_RETURN_IF_ERROR(w->CutTail(good_bytes));
  return w;
}

JournalWriter::~JournalWriter() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

Result<uint64_t> JournalWriter::FileSize() const {
  if (log_) return log_->size_bytes();  // ours alone since it was renamed into place
  struct stat st;
  if (::fstat(lock_fd_, &st) != 0) return OsFailure("journal " + path_ + ": fstat failed", errno);
  return static_cast<uint64_t>(st.st_size);
}

Status JournalWriter::CutTail(uint64_t good_bytes, const RewriteHook& hook) {
  ATENA_ASSIGN_OR_RETURN(const uint64_t size, FileSize());
  if (size < good_bytes) {
    return Status::FailedPrecondition(
        "journal " + path_ + ": is " + std::to_string(size) + " bytes, shorter than the good prefix of " +
        std::to_string(good_bytes) + " bytes it was read with (changed meanwhile?)");
  }
  if (log_ && size == good_bytes) return Status::Ok();
  // Neither a first-format file nor one we hold only by Lock's descriptor can be appended to: the
  // kept records go into a new record log (streamed, one record in memory at a time).
  const char* what = "rewriting its good prefix";
  ATENA_ASSIGN_OR_RETURN(std::unique_ptr<RecordLog> next, StartRewrite(what));
  Status copied;
  auto scan = ScanRecords(path_, [&](const JournalEntry&, std::string_view body, uint64_t end) {
    if (end <= good_bytes && copied.ok()) copied = next->Append(kJournalRecordType, body);
  });
  if (!scan.ok()) return Abandon(std::move(next), what, scan.status());
  if (!copied.ok()) return Abandon(std::move(next), what, copied);
  return FinishRewrite(std::move(next), what, hook, /*count=*/false);
}

Status JournalWriter::Append(const JournalEntry& e) {
  ATENA_ASSIGN_OR_RETURN_WITH(const std::string body, Encode(e), "journal " + path_);
  if (!log_) ATENA_RETURN_IF_ERROR(CutTail(size_));
  // A rewrite whose rename may not be durable yet: nothing goes on top of it until it is.
  if (dir_unsynced_) ATENA_RETURN_IF_ERROR(SyncDir());
  const uint64_t start = log_->size_bytes();
  if (const Status st = log_->Append(kJournalRecordType, body); !st.ok()) return Named(st);
  if (const Status st = log_->Sync(); !st.ok()) {
    // Not durable, so the caller does not act on it: it must not be replayed either. (The log
    // refuses every later call: record_log.h.)
    (void)::truncate(path_.c_str(), static_cast<off_t>(start));
    return Named(st);
  }
  size_ = log_->size_bytes();
  return Status::Ok();
}

Status JournalWriter::SyncDir() {
  const std::string dir = DirOf(path_);
  Fd dfd{::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC)};
  if (dfd.fd < 0) return OsFailure("journal " + path_ + ": cannot open its directory " + dir, errno);
  if (::fsync(dfd.fd) != 0)
    return Status::IoError("journal " + path_ + ": fsync of its directory " + dir +
                           " failed (the compacted journal may not survive a crash): " + ErrnoText(errno));
  dir_unsynced_ = false;
  return Status::Ok();
}

Status JournalWriter::Rewrite(const std::vector<JournalEntry>& records, const RewriteHook& hook) {
  const char* what = "compaction";
  ATENA_ASSIGN_OR_RETURN(std::unique_ptr<RecordLog> next, StartRewrite(what));
  for (const JournalEntry& e : records) {
    Result<std::string> body = Encode(e);
    if (!body.ok()) return Abandon(std::move(next), what, body.status());
    if (const Status st = next->Append(kJournalRecordType, *body); !st.ok())
      return Abandon(std::move(next), what, st);
  }
  return FinishRewrite(std::move(next), what, hook, /*count=*/true);
}

Result<std::unique_ptr<RecordLog>> JournalWriter::StartRewrite(const char* what) {
  const std::string temp = TempPath(path_);
  if (::unlink(temp.c_str()) != 0 && errno != ENOENT)
    return OsFailure("journal " + path_ + ": " + what + ": cannot remove an old " + temp, errno);
  // Locked before it becomes the journal: from the rename on, whoever opens the path finds the
  // new file locked, and one that opened the old file and locks it after we let go of it sees
  // that it is no longer the journal (Lock compares inodes).
  auto log = RecordLog::Open(temp, nullptr);
  if (!log.ok()) {
    (void)::unlink(temp.c_str());
    return Status(log.code(),
                  "journal " + path_ + ": " + what + ": " + log.message() + " (the journal is unchanged)");
  }
  return std::move(log).value();
}

Status JournalWriter::FinishRewrite(std::unique_ptr<RecordLog> next, const char* what,
                                    const RewriteHook& hook, bool count) {
  const std::string temp = TempPath(path_);
  if (hook) hook(RewriteStep::kWritten, temp);
  if (const Status st = next->Sync(); !st.ok()) return Abandon(std::move(next), what, st);
  if (hook) hook(RewriteStep::kSynced, temp);
  if (::rename(temp.c_str(), path_.c_str()) != 0)
    return Abandon(std::move(next), what, OsFailure("rename of " + temp + " failed", errno));
  if (hook) hook(RewriteStep::kRenamed, temp);
  // The path names the new file now: it is the journal whatever happens next.
  std::unique_ptr<RecordLog> old_log = std::exchange(log_, std::move(next));
  const int old_fd = std::exchange(lock_fd_, -1);
  size_ = log_->size_bytes();
  if (count) ++rewrites_;
  dir_unsynced_ = true;
  const Status synced = SyncDir();
  if (synced.ok() && hook) hook(RewriteStep::kDirSynced, temp);
  old_log.reset();
  if (old_fd >= 0) ::close(old_fd);
  return synced;
}

Status JournalWriter::Abandon(std::unique_ptr<RecordLog> next, const char* what, const Status& why) {
  next.reset();
  (void)::unlink(TempPath(path_).c_str());
  return Status(why.code(),
                "journal " + path_ + ": " + what + ": " + why.message() + " (the journal is unchanged)");
}

Status JournalWriter::Named(const Status& st) const {
  // The log was opened as TempPath and renamed: its messages start with a name that is gone.
  std::string m = st.message();
  const std::string opened_as = TempPath(path_) + ": ";
  if (m.compare(0, opened_as.size(), opened_as) == 0) m.erase(0, opened_as.size());
  return Status(st.code(), "journal " + path_ + ": " + m);
}

// ---- JournalDigest ----

void JournalDigest::Add(const JournalEntry& e) {
  const uint64_t position = ++records_;
  max_seq_ = std::max(max_seq_, e.seq);
  const Key key(e.agent_id, e.episode_uid);
  const bool finishing = e.kind == JournalEntry::Kind::kConfirmed || e.kind == JournalEntry::Kind::kCancelled;
  if (e.compacted && finishing) {
    finished_.push_back({e, position});
    while (finished_.size() > std::max(limits_.history, limits_.max_tombstones)) finished_.pop_front();
    return;
  }
  if (e.kind == JournalEntry::Kind::kDecided) {
    open_[key] = Open{e, std::nullopt, position};
    return;
  }
  auto it = open_.find(key);
  if (it == open_.end()) return;
  switch (e.kind) {
    case JournalEntry::Kind::kSent:
      it->second.sent = e;
      break;
    case JournalEntry::Kind::kUndone:  // (older journals: also a cancellation)
      if (!it->second.sent) open_.erase(it);
      break;
    case JournalEntry::Kind::kCancelled:  // a sent decision is the learner's to answer: it stays
      if (!it->second.sent) Finish(it, e);
      break;
    case JournalEntry::Kind::kConfirmed:
      Finish(it, e);
      break;
    case JournalEntry::Kind::kDecided:
      break;
  }
}

void JournalDigest::Finish(std::map<Key, Open>::iterator it, const JournalEntry& e) {
  Finished f;
  f.record = e;
  f.record.instr_id = it->second.decided.instr_id;
  f.record.success = it->second.decided.success;
  f.record.compacted = false;
  f.position = records_;
  finished_.push_back(std::move(f));
  while (finished_.size() > std::max(limits_.history, limits_.max_tombstones)) finished_.pop_front();
  open_.erase(it);
}

std::vector<const JournalDigest::Open*> JournalDigest::open() const {
  std::vector<const Open*> out;
  out.reserve(open_.size());
  for (const auto& [key, o] : open_) out.push_back(&o);
  std::sort(out.begin(), out.end(), [](const Open* a, const Open* b) { return a->position < b->position; });
  return out;
}

std::vector<JournalDigest::Finished> JournalDigest::Kept(uint64_t wall_ms) const {
  std::vector<Finished> out;
  const size_t n = finished_.size();
  for (size_t i = 0; i < n; ++i) {
    Finished f = finished_[i];
    f.shown = n - i <= limits_.history;
    f.tombstone = n - i <= limits_.max_tombstones && f.record.unix_ms + limits_.tombstone_ms >= wall_ms;
    if (f.shown || f.tombstone) out.push_back(std::move(f));
  }
  return out;
}

std::vector<JournalEntry> JournalDigest::Compacted(uint64_t wall_ms) const {
  std::vector<std::pair<uint64_t, JournalEntry>> items;  // (position, record); a SENT just after its DECIDED
  for (const auto& [key, o] : open_) {
    items.emplace_back(o.position, o.decided);
    if (o.sent) items.emplace_back(o.position, *o.sent);
  }
  for (Finished& f : Kept(wall_ms)) {
    f.record.compacted = true;
    items.emplace_back(f.position, std::move(f.record));
  }
  std::stable_sort(items.begin(), items.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<JournalEntry> out;
  out.reserve(items.size());
  uint64_t seq = max_seq_ >= items.size() ? max_seq_ - items.size() + 1 : 1;
  for (auto& [position, e] : items) {
    e.seq = seq++;
    out.push_back(std::move(e));
  }
  return out;
}

void JournalDigest::Forget(uint64_t wall_ms) {
  const size_t n = finished_.size();
  std::deque<Finished> kept;
  for (size_t i = 0; i < n; ++i) {
    const Finished& f = finished_[i];
    if (n - i <= limits_.history ||
        (n - i <= limits_.max_tombstones && f.record.unix_ms + limits_.tombstone_ms >= wall_ms))
      kept.push_back(f);
  }
  finished_ = std::move(kept);
}

}  // namespace atena::console
