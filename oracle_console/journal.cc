#include "oracle_console/journal.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "common/core/hash.h"
#include "proto/journal.pb.h"

namespace atena::console {

namespace {

constexpr uint64_t kMaxRecordBytes = 1 << 20;  // a record longer than this is damage, not data
constexpr size_t kChecksumBytes = 8;

std::string ErrnoText(int err) { return std::strerror(err); }

// Decodes a base-128 varint at data[*pos, n). Returns false (pos unchanged) when it runs off the
// end (`*truncated` set) or is longer than 10 bytes / overflows 64 bits (`*truncated` clear).
bool ReadVarint(const unsigned char* data, size_t n, size_t* pos, uint64_t* value, bool* truncated) {
  uint64_t v = 0;
  size_t p = *pos;
  for (int i = 0; i < 10; ++i) {
    if (p >= n) {
      *truncated = true;
      return false;
    }
    const unsigned char b = data[p++];
    if (i == 9 && b > 1) break;  // bits beyond 64
    v |= static_cast<uint64_t>(b & 0x7f) << (7 * i);
    if ((b & 0x80) == 0) {
      *pos = p;
      *value = v;
      return true;
    }
  }
  *truncated = false;
  return false;
}

void AppendVarint(uint64_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

uint64_t LoadLe64(const unsigned char* p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

void AppendLe64(uint64_t v, std::string* out) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

Status WriteAll(int fd, const std::string& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      return Status::Error(ErrnoText(errno));
    }
    if (w == 0) return Status::Error("write returned 0");
    done += static_cast<size_t>(w);
  }
  return Status::Ok();
}

// One record parsed from the front of a buffer.
struct Parsed {
  enum { kRecord, kNeedMore, kBad } what = kBad;
  size_t consumed = 0;  // kRecord: its frame's length
  std::string why;      // kNeedMore: what is missing should the file end here; kBad: what is wrong
  proto::JournalRecord rec;
};

Parsed ParseFrame(const unsigned char* data, size_t n) {
  Parsed out;
  size_t p = 0;
  uint64_t len = 0;
  bool truncated = false;
  if (!ReadVarint(data, n, &p, &len, &truncated)) {
    out.what = truncated ? Parsed::kNeedMore : Parsed::kBad;
    out.why = truncated ? "truncated record length" : "malformed record length";
    return out;
  }
  if (len > kMaxRecordBytes) {
    out.why = "absurd record length " + std::to_string(len);
    return out;
  }
  if (n - p < len) {
    out.what = Parsed::kNeedMore;
    out.why = "truncated record (" + std::to_string(len) + " bytes announced, " + std::to_string(n - p) +
              " present)";
    return out;
  }
  const unsigned char* body = data + p;
  p += len;
  if (n - p < kChecksumBytes) {
    out.what = Parsed::kNeedMore;
    out.why = "truncated checksum";
    return out;
  }
  const uint64_t stored = LoadLe64(data + p);
  p += kChecksumBytes;
  if (stored != Checksum64(body, len)) {
    out.why = "checksum mismatch";
    return out;
  }
  if (!out.rec.ParseFromArray(body, static_cast<int>(len))) {
    out.why = "unparsable record";
    return out;
  }
  const int kind = static_cast<int>(out.rec.kind());
  if (kind < proto::JOURNAL_DECIDED || kind > proto::JOURNAL_CANCELLED) {
    out.why = "unknown record kind " + std::to_string(kind);
    return out;
  }
  out.what = Parsed::kRecord;
  out.consumed = p;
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

// The framed bytes of one record: varint length, the record, its checksum.
Result<std::string> Frame(const JournalEntry& e) {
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
  if (!rec.SerializeToString(&body)) return Status::Error("cannot serialize record");
  if (body.size() > kMaxRecordBytes)
    return Status::Error("record of " + std::to_string(body.size()) + " bytes is too long");
  std::string frame;
  frame.reserve(body.size() + 10 + kChecksumBytes);
  AppendVarint(body.size(), &frame);
  frame += body;
  AppendLe64(Checksum64(body.data(), body.size()), &frame);
  return frame;
}

std::string DirOf(const std::string& path) {
  const size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

}  // namespace

Result<JournalScan> ScanJournal(const std::string& path,
                                const std::function<void(const JournalEntry&)>& visit) {
  JournalScan out;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) return out;
    return Status::Error("journal " + path + ": cannot open for reading: " + ErrnoText(err));
  }
  std::string buf;  // unparsed bytes; buf[0] is at file offset out.good_bytes
  size_t pos = 0;   // parsed prefix of buf
  bool eof = false;
  std::string why;
  char chunk[1 << 16];
  for (;;) {
    const auto* data = reinterpret_cast<const unsigned char*>(buf.data()) + pos;
    const size_t n = buf.size() - pos;
    if (n == 0 && eof) break;
    Parsed r = n == 0 ? Parsed{Parsed::kNeedMore, 0, "", {}} : ParseFrame(data, n);
    if (r.what == Parsed::kRecord) {
      visit(FromRecord(r.rec));
      ++out.records;
      pos += r.consumed;
      out.good_bytes += r.consumed;
      continue;
    }
    if (r.what == Parsed::kBad || eof) {
      why = r.why;
      break;
    }
    buf.erase(0, pos);  // keeps the buffer at most one record (and a chunk) long
    pos = 0;
    const ssize_t got = ::read(fd, chunk, sizeof chunk);
    if (got < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      return Status::Error("journal " + path + ": read failed: " + ErrnoText(err));
    }
    if (got == 0)
      eof = true;
    else
      buf.append(chunk, static_cast<size_t>(got));
  }
  // What lies beyond the damage is not read: its length is the file's size minus the good prefix.
  struct stat st;
  const uint64_t size = ::fstat(fd, &st) == 0 ? static_cast<uint64_t>(st.st_size) : out.good_bytes;
  ::close(fd);
  if (!why.empty()) {
    out.damage = "journal " + path + ": record " + std::to_string(out.records + 1) + " at byte offset " +
                 std::to_string(out.good_bytes) + ": " + why + "; the " +
                 std::to_string(size - std::min(size, out.good_bytes)) +
                 " bytes from there on are ignored, the " + std::to_string(out.records) +
                 " records before it kept";
  }
  return out;
}

Result<JournalContents> ReadJournal(const std::string& path) {
  JournalContents out;
  auto scan = ScanJournal(path, [&](const JournalEntry& e) { out.entries.push_back(e); });
  if (!scan.ok()) return scan.status();
  out.good_bytes = scan->good_bytes;
  out.damage = scan->damage;
  return out;
}

Result<std::unique_ptr<JournalWriter>> JournalWriter::Lock(const std::string& path) {
  // A rewrite by the holder can replace the file between our open and our lock: the lock we get
  // then is on a file that is no longer the journal, and we look again.
  for (int attempt = 0; attempt < 5; ++attempt) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) return Status::Error("journal " + path + ": cannot open for appending: " + ErrnoText(errno));
    std::unique_ptr<JournalWriter> w(new JournalWriter());
    w->fd_ = fd;
    w->path_ = path;
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      if (err == EWOULDBLOCK)
        return Status::FailedPrecondition("journal " + path +
                                          ": in use by another process (a second labeler with the same id?)");
      return Status::Error("journal " + path + ": cannot lock: " + ErrnoText(err));
    }
    struct stat held, named;
    if (::fstat(fd, &held) != 0)
      return Status::Error("journal " + path + ": fstat failed: " + ErrnoText(errno));
    if (::stat(path.c_str(), &named) != 0 || named.st_ino != held.st_ino || named.st_dev != held.st_dev)
      continue;  // replaced (or removed) meanwhile
    w->size_ = static_cast<uint64_t>(held.st_size);
    // Ours now: a new file a rewrite left beside it did not become the journal (it is renamed
    // only once complete), so the journal itself is whole and the leftover goes.
    const std::string temp = TempPath(path);
    if (::unlink(temp.c_str()) == 0)
      w->removed_temp_ = true;
    else if (errno != ENOENT)
      return Status::Error("journal " + path + ": cannot remove the leftover " + temp + ": " +
                           ErrnoText(errno));
    return w;
  }
  return Status::FailedPrecondition("journal " + path +
                                    ": replaced by another process while being locked (in use?)");
}

Result<std::unique_ptr<JournalWriter>> JournalWriter::Open(const std::string& path, uint64_t good_bytes) {
  auto w = Lock(path);
  if (!w.ok()) return w.status();
  ATENA_RETURN_IF_ERROR((*w)->CutTail(good_bytes));
  return w;
}

Status JournalWriter::CutTail(uint64_t good_bytes) {
  struct stat st;
  if (::fstat(fd_, &st) != 0)
    return Status::Error("journal " + path_ + ": fstat failed: " + ErrnoText(errno));
  const auto size = static_cast<uint64_t>(st.st_size);
  if (size < good_bytes) {
    return Status::Error("journal " + path_ + ": is " + std::to_string(size) +
                         " bytes, shorter than the good prefix of " + std::to_string(good_bytes) +
                         " bytes it was read with (changed meanwhile?)");
  }
  if (size > good_bytes) {
    if (::ftruncate(fd_, static_cast<off_t>(good_bytes)) != 0)
      return Status::Error("journal " + path_ + ": cannot cut the damaged tail at byte " +
                           std::to_string(good_bytes) + ": " + ErrnoText(errno));
    if (::fsync(fd_) != 0) return Status::Error("journal " + path_ + ": fsync failed: " + ErrnoText(errno));
  }
  size_ = good_bytes;
  return Status::Ok();
}

JournalWriter::~JournalWriter() {
  if (fd_ >= 0) ::close(fd_);
}

Status JournalWriter::Append(const JournalEntry& e) {
  auto frame_or = Frame(e);
  if (!frame_or.ok()) return Status::Error("journal " + path_ + ": " + frame_or.message());
  const std::string& frame = *frame_or;
  // A rewrite whose rename may not be durable yet: nothing goes on top of it until it is.
  if (dir_unsynced_) ATENA_RETURN_IF_ERROR(SyncDir());

  // Where this record starts, so that a failed write can be cut off again: otherwise its partial
  // bytes would hide every later record from the reader. A record whose append reported an error
  // must not be replayed either (the caller did not act on it).
  const off_t start = ::lseek(fd_, 0, SEEK_END);
  auto cut = [&] {
    if (start >= 0 && ::ftruncate(fd_, start) != 0) {
      // Best effort: the reader stops at a partial record anyway.
    }
  };
  const Status st = WriteAll(fd_, frame);
  if (!st.ok()) {
    cut();
    return Status::Error("journal " + path_ + ": write failed: " + st.message());
  }
  if (::fsync(fd_) != 0) {
    const int err = errno;
    cut();
    return Status::Error("journal " + path_ + ": fsync failed: " + ErrnoText(err));
  }
  size_ = start >= 0 ? static_cast<uint64_t>(start) + frame.size() : size_ + frame.size();
  return Status::Ok();
}

Status JournalWriter::SyncDir() {
  const std::string dir = DirOf(path_);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0)
    return Status::Error("journal " + path_ + ": cannot open its directory " + dir + ": " + ErrnoText(errno));
  const int rc = ::fsync(dfd);
  const int err = errno;
  ::close(dfd);
  if (rc != 0)
    return Status::Error("journal " + path_ + ": fsync of its directory " + dir +
                         " failed (the compacted journal may not survive a crash): " + ErrnoText(err));
  dir_unsynced_ = false;
  return Status::Ok();
}

Status JournalWriter::Rewrite(const std::vector<JournalEntry>& records, const RewriteHook& hook) {
  std::string bytes;
  for (const JournalEntry& e : records) {
    auto f = Frame(e);
    if (!f.ok()) return Status::Error("journal " + path_ + ": compaction: " + f.message());
    bytes += *f;
  }
  const std::string temp = TempPath(path_);
  if (::unlink(temp.c_str()) != 0 && errno != ENOENT)
    return Status::Error("journal " + path_ + ": cannot remove an old " + temp + ": " + ErrnoText(errno));
  const int tfd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
  if (tfd < 0) return Status::Error("journal " + path_ + ": cannot create " + temp + ": " + ErrnoText(errno));
  auto abandon = [&](const std::string& what, int err) {
    ::close(tfd);
    ::unlink(temp.c_str());
    return Status::Error("journal " + path_ + ": compaction: " + what +
                         (err != 0 ? ": " + ErrnoText(err) : "") + " (the journal is unchanged)");
  };
  // Locked before it becomes the journal: from the rename on, whoever opens the path finds the
  // new file locked, and one that opened the old file and locks it after we let go of it sees
  // that it is no longer the journal (Lock compares inodes).
  if (::flock(tfd, LOCK_EX | LOCK_NB) != 0) return abandon("cannot lock " + temp, errno);
  if (const Status st = WriteAll(tfd, bytes); !st.ok())
    return abandon("write of " + temp + " failed: " + st.message(), 0);
  if (hook) hook(RewriteStep::kWritten, temp);
  if (::fsync(tfd) != 0) return abandon("fsync of " + temp + " failed", errno);
  if (hook) hook(RewriteStep::kSynced, temp);
  if (::rename(temp.c_str(), path_.c_str()) != 0) return abandon("rename of " + temp + " failed", errno);
  if (hook) hook(RewriteStep::kRenamed, temp);
  // The path names the new file now: it is the journal whatever happens next.
  const int old = fd_;
  fd_ = tfd;
  size_ = bytes.size();
  ++rewrites_;
  dir_unsynced_ = true;
  const Status synced = SyncDir();
  if (synced.ok() && hook) hook(RewriteStep::kDirSynced, temp);
  ::close(old);
  return synced;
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
