#include "common/core/record_log.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "common/core/hash.h"
#include "common/core/json_file.h"

namespace atena {

namespace {

constexpr char kMagic[8] = {'A', 'T', 'E', 'N', 'A', 'L', 'O', 'G'};
constexpr uint8_t kVersion = 1;
constexpr size_t kHeaderSize = sizeof(kMagic) + 1;
constexpr size_t kFrameHead = 5;  // u32 length + u8 type
constexpr size_t kFrameTail = 8;  // u64 checksum

Status OsError(const std::string& what) {
  const int e = errno;
  const std::string m = what + " (" + std::strerror(e) + ")";
  return e == ENOENT ? Status::NotFound(m) : Status::IoError(m);
}

std::string Header() {
  std::string h(kMagic, sizeof(kMagic));
  h.push_back(static_cast<char>(kVersion));
  return h;
}

void PutU32(unsigned char* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
void PutU64(unsigned char* p, uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
uint32_t GetU32(const unsigned char* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  return v;
}
uint64_t GetU64(const unsigned char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return v;
}

// The frame around a payload: head = length ‖ type, tail = checksum over head and payload.
struct Frame {
  unsigned char head[kFrameHead];
  unsigned char tail[kFrameTail];
};
uint64_t FrameChecksum(const unsigned char* head, const void* payload, size_t n) {
  return Checksum64(payload, n, Checksum64(head, kFrameHead));
}
Frame MakeFrame(uint8_t type, std::string_view payload) {
  Frame f;
  PutU32(f.head, static_cast<uint32_t>(payload.size()));
  f.head[4] = type;
  PutU64(f.tail, FrameChecksum(f.head, payload.data(), payload.size()));
  return f;
}

// Loops over short writes and EINTR. Advances `iov` in place.
Status WriteAllV(int fd, struct iovec* iov, int n, const std::string& what) {
  while (n > 0 && iov->iov_len == 0) ++iov, --n;
  while (n > 0) {
    const ssize_t w = ::writev(fd, iov, n);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) return OsError(what);
    if (w == 0) return Status::IoError(what + " (wrote 0 bytes)");
    size_t left = static_cast<size_t>(w);
    while (n > 0 && left >= iov->iov_len) left -= iov->iov_len, ++iov, --n;
    if (n > 0) {
      iov->iov_base = static_cast<char*>(iov->iov_base) + left;
      iov->iov_len -= left;
    }
    while (n > 0 && iov->iov_len == 0) ++iov, --n;
  }
  return Status::Ok();
}

Status WriteAll(int fd, const std::string& bytes, const std::string& what) {
  struct iovec iov = {const_cast<char*>(bytes.data()), bytes.size()};
  return WriteAllV(fd, &iov, 1, what);
}

// Reads exactly n bytes at off (the caller checked they exist; a short read means the file shrank
// under us, which another writer would do: an I/O error, not a torn tail).
Status ReadExactly(int fd, void* buf, size_t n, uint64_t off, const std::string& what) {
  size_t done = 0;
  while (done < n) {
    const ssize_t r = ::pread(fd, static_cast<char*>(buf) + done, n - done, static_cast<off_t>(off + done));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return OsError(what);
    if (r == 0) return Status::IoError(what + " (file shrank while being read)");
    done += static_cast<size_t>(r);
  }
  return Status::Ok();
}

Status SyncDirOf(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return OsError(dir + ": cannot open directory to fsync it");
  Status st;
  if (::fsync(dfd) != 0) st = OsError(dir + ": directory fsync failed");
  ::close(dfd);
  return st;
}

Status LockExclusive(int fd, const std::string& path) {
  while (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EINTR) continue;
    if (errno == EWOULDBLOCK) {
      return Status::FailedPrecondition(path + ": record log is open in another writer (flock held)");
    }
    return OsError(path + ": flock failed");
  }
  return Status::Ok();
}

// Scans the records after the header; stops at the first one that is not whole and valid.
// Returns the end of the valid prefix; fills `detail` when it is not the end of the file.
Result<uint64_t> Scan(int fd, uint64_t size, const std::string& path, std::vector<LogRecord>* out,
                      long* count, std::string* detail) {
  uint64_t off = kHeaderSize;
  std::string scratch;
  while (off < size) {
    const uint64_t remain = size - off;
    const std::string at = "byte " + std::to_string(off);
    if (remain < kFrameHead + kFrameTail) {
      *detail = "incomplete record at " + at + " (" + std::to_string(remain) + " bytes left)";
      break;
    }
    unsigned char head[kFrameHead];
    ATENA_RETURN_IF_ERROR(ReadExactly(fd, head, kFrameHead, off, path + ": read failed at " + at));
    const uint64_t len = GetU32(head);
    if (len > kMaxLogPayload) {
      *detail = "record at " + at + ": length " + std::to_string(len) + " exceeds the 256 MiB limit";
      break;
    }
    if (kFrameHead + len + kFrameTail > remain) {
      *detail = "record at " + at + ": length " + std::to_string(len) + " runs past the end of the file (" +
                std::to_string(size) + " bytes)";
      break;
    }
    std::string& body = out ? out->emplace_back().payload : scratch;
    body.resize(len + kFrameTail);
    ATENA_RETURN_IF_ERROR(
        ReadExactly(fd, body.data(), body.size(), off + kFrameHead, path + ": read failed at " + at));
    const uint64_t stored = GetU64(reinterpret_cast<const unsigned char*>(body.data()) + len);
    body.resize(len);
    if (stored != FrameChecksum(head, body.data(), len)) {
      if (out) out->pop_back();
      *detail = "checksum mismatch in the record at " + at;
      break;
    }
    if (out) out->back().type = head[4];
    ++*count;
    off += kFrameHead + len + kFrameTail;
  }
  return off;
}

}  // namespace

Result<std::unique_ptr<RecordLog>> RecordLog::Open(const std::string& path, std::vector<LogRecord>* existing,
                                                   LogOpenReport* report) {
  if (report) *report = LogOpenReport{};
  int fd = ::open(path.c_str(), O_RDWR | O_APPEND | O_CLOEXEC);
  if (fd < 0 && errno == ENOENT) {
    // Created through temp + rename, so the path never names a file without its whole header.
    ATENA_RETURN_IF_ERROR(WriteFileAtomically(path, Header(), /*durable=*/true));
    fd = ::open(path.c_str(), O_RDWR | O_APPEND | O_CLOEXEC);
  }
  if (fd < 0) return OsError(path + ": cannot open record log");
  auto fail = [fd](Status st) {
    ::close(fd);
    return st;
  };
  if (Status st = LockExclusive(fd, path); !st.ok()) return fail(st);
  struct stat sb;
  if (::fstat(fd, &sb) != 0) return fail(OsError(path + ": fstat failed"));
  const uint64_t size = static_cast<uint64_t>(sb.st_size);
  if (size < kHeaderSize) {
    return fail(Status::Corruption(path + ": not a record log (" + std::to_string(size) +
                                   " bytes, shorter than the header)"));
  }
  unsigned char header[kHeaderSize];
  if (Status st = ReadExactly(fd, header, kHeaderSize, 0, path + ": cannot read header"); !st.ok()) {
    return fail(st);
  }
  if (std::memcmp(header, kMagic, sizeof(kMagic)) != 0) {
    return fail(Status::Corruption(path + ": not a record log (bad magic header)"));
  }
  if (header[sizeof(kMagic)] != kVersion) {
    return fail(Status::Corruption(path + ": record log format version " +
                                   std::to_string(header[sizeof(kMagic)]) + ", this build reads " +
                                   std::to_string(kVersion)));
  }
  // A Rewrite that crashed before its rename left this; the log itself is the old, whole one. We
  // hold the lock, so no live Rewrite is writing it.
  (void)::unlink((path + ".tmp").c_str());

  long count = 0;
  std::string detail;
  auto end = Scan(fd, size, path, existing, &count, &detail);
  if (!end.ok()) return fail(end.status());
  if (*end < size) {
    if (::ftruncate(fd, static_cast<off_t>(*end)) != 0) {
      return fail(OsError(path + ": cannot cut the torn tail (" + detail + ")"));
    }
    if (::fsync(fd) != 0) return fail(OsError(path + ": fsync after cutting the torn tail failed"));
  }
  if (report) {
    report->records = count;
    report->torn_bytes = size - *end;
    report->detail = detail;
  }
  return std::unique_ptr<RecordLog>(new RecordLog(path, fd, *end, count));
}

RecordLog::~RecordLog() {
  if (fd_ >= 0) ::close(fd_);
}

Status RecordLog::Append(uint8_t type, std::string_view payload) {
  if (!failed_.ok()) return failed_;
  if (payload.size() > kMaxLogPayload) {
    return Status::InvalidArgument(path_ + ": record payload of " + std::to_string(payload.size()) +
                                   " bytes exceeds the 256 MiB limit");
  }
  Frame f = MakeFrame(type, payload);
  struct iovec iov[3] = {
      {f.head, kFrameHead}, {const_cast<char*>(payload.data()), payload.size()}, {f.tail, kFrameTail}};
  Status st = WriteAllV(fd_, iov, 3, path_ + ": append failed at byte " + std::to_string(size_));
  if (!st.ok()) {
    // Leave only whole records behind, so the next Append does not follow a partial one.
    if (::ftruncate(fd_, static_cast<off_t>(size_)) != 0) {
      failed_ = OsError(path_ + ": cannot cut a failed append back to byte " + std::to_string(size_))
                    .WithContext(st.message());
      return failed_;
    }
    return st;
  }
  size_ += kFrameHead + payload.size() + kFrameTail;
  ++records_;
  return Status::Ok();
}

Status RecordLog::Sync() {
  if (!failed_.ok()) return failed_;
  int rc;
  do rc = ::fdatasync(fd_);
  while (rc != 0 && errno == EINTR);
  if (rc != 0) failed_ = OsError(path_ + ": fdatasync failed");
  return failed_;
}

Status RecordLog::Rewrite(const std::vector<LogRecord>& records) {
  if (!failed_.ok()) return failed_;
  for (const auto& r : records) {
    if (r.payload.size() > kMaxLogPayload) {
      return Status::InvalidArgument(path_ + ": rewrite with a record payload of " +
                                     std::to_string(r.payload.size()) + " bytes (limit 256 MiB)");
    }
  }
  // Not WriteFileAtomically: the new file must be locked before it takes the path (no other
  // writer may slip in between) and it stays open as the append target.
  const std::string tmp = path_ + ".tmp";
  const int tfd = ::open(tmp.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (tfd < 0) return OsError(tmp + ": cannot create");
  auto abandon = [&](Status st) {
    ::close(tfd);
    (void)::unlink(tmp.c_str());
    return st;
  };
  if (Status st = LockExclusive(tfd, tmp); !st.ok()) return abandon(st);
  constexpr size_t kChunk = 1 << 20;
  std::string buf = Header();
  uint64_t size = 0;
  for (const auto& r : records) {
    const Frame f = MakeFrame(r.type, r.payload);
    buf.append(reinterpret_cast<const char*>(f.head), kFrameHead);
    buf.append(r.payload);
    buf.append(reinterpret_cast<const char*>(f.tail), kFrameTail);
    if (buf.size() >= kChunk) {
      if (Status st = WriteAll(tfd, buf, tmp + ": write failed"); !st.ok()) return abandon(st);
      size += buf.size();
      buf.clear();
    }
  }
  if (Status st = WriteAll(tfd, buf, tmp + ": write failed"); !st.ok()) return abandon(st);
  size += buf.size();
  if (::fsync(tfd) != 0) return abandon(OsError(tmp + ": fsync failed"));
  if (std::rename(tmp.c_str(), path_.c_str()) != 0) return abandon(OsError(path_ + ": rename failed"));
  ::close(fd_);
  fd_ = tfd;
  size_ = size;
  records_ = static_cast<long>(records.size());
  // Without it a power loss may bring the old file back after we reported the new one durable.
  failed_ = SyncDirOf(path_);
  return failed_;
}

}  // namespace atena
