// Test doubles for the label exchange: the learner's side of it in a few lines (requests on
// reused slots, a LabelAck for every Label, loss on demand), and a scratch directory on tmpfs
// where there is one (tests that fsync thousands of times).
#pragma once

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "common/service/local_channel.h"
#include "common/service/messages.h"
#include "tests/support/test_util.h"

namespace atena::testing {

// Offsets where each record of a console journal starts, and the file's end: after the
// record-log header, u32 length, type, bytes, 8-byte checksum; in a first-format journal (no
// header), varint length, bytes, 8-byte checksum.
inline std::vector<uint64_t> RecordStarts(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string b((std::istreambuf_iterator<char>(in)), {});
  std::vector<uint64_t> out;
  const std::string header = std::string("ATENALOG") + '\1';
  if (b.compare(0, header.size(), header) == 0) {
    for (size_t p = header.size(); p < b.size();) {
      out.push_back(p);
      uint64_t len = 0;
      for (int i = 3; i >= 0; --i)
        len = (len << 8) | static_cast<unsigned char>(p + i < b.size() ? b[p + i] : 0);
      p += 4 + 1 + len + 8;
    }
    out.push_back(b.size());
    return out;
  }
  size_t p = 0;
  while (p < b.size()) {
    out.push_back(p);
    uint64_t len = 0;
    int shift = 0;
    unsigned char c = 0;
    do {
      c = static_cast<unsigned char>(b[p++]);
      len |= static_cast<uint64_t>(c & 0x7f) << shift;
      shift += 7;
    } while ((c & 0x80) != 0 && p < b.size());
    p += len + 8;
  }
  out.push_back(b.size());
  return out;
}

// The learner `learner` (incarnation `epoch`) tells `labeler` what became of its Label for
// (agent, uid).
inline LabelAckMsg LabelAckTo(const std::string& labeler, const std::string& agent, uint64_t uid,
                              LabelOutcome outcome, uint64_t epoch, const std::string& learner = "learner") {
  LabelAckMsg a;
  a.labeler_id = labeler;
  a.agent_id = agent;
  a.episode_uid = uid;
  a.outcome = outcome;
  a.learner_id = learner;
  a.learner_epoch = epoch;
  return a;
}

// The learner as the labelers see it: opens LabelRequests on the lowest free slot, closes them
// when a Label is applied (closed_by = the labeler) or times out, answers every Label with a
// LabelAck (applied / duplicate / unknown), and can drop Labels or acks to simulate loss.
class FakeLearner {
 public:
  using Key = std::pair<std::string, uint64_t>;

  // Over any transport (the endpoints are borrowed).
  FakeLearner(Writer<LabelRequestMsg>* requests, Reader<LabelMsg>* labels, Writer<LabelAckMsg>* acks,
              std::string id = "learner")
      : requests_(requests), labels_(labels), acks_(acks), id_(std::move(id)) {}
  FakeLearner(LocalTopic<LabelRequestMsg>* requests, LocalTopic<LabelMsg>* labels,
              LocalTopic<LabelAckMsg>* acks, std::string id = "learner")
      : FakeLearner(requests->NewWriter(), labels->NewReader(), acks->NewWriter(), std::move(id)) {}

  // Opens a request for (agent, uid).
  LabelRequestMsg Open(const std::string& agent, uint64_t uid) {
    LabelRequestMsg r;
    r.learner_id = id_;
    r.learner_epoch = epoch_;
    r.slot = FreeSlot();
    r.agent_id = agent;
    r.episode_uid = uid;
    r.open = true;
    r.instr_id = agent + "_" + std::to_string(uid);
    open_[{agent, uid}] = r;
    (void)requests_->Write(r);
    return r;
  }
  // Opens a request with the given contents (its key fields and slot are the learner's).
  void Open(LabelRequestMsg r) {
    r.learner_id = id_;
    r.learner_epoch = epoch_;
    r.slot = FreeSlot();
    r.open = true;
    open_[{r.agent_id, r.episode_uid}] = r;
    (void)requests_->Write(r);
  }
  // Closes an open request without a label from the labelers ("timeout", or another labeler).
  void Close(const Key& k, const std::string& by) {
    auto it = open_.find(k);
    if (it == open_.end()) return;
    LabelRequestMsg r = it->second;
    r.open = false;
    r.closed_by = by;
    open_.erase(it);
    (void)requests_->Write(r);
  }
  // What a late-joining reader of a TRANSIENT_LOCAL topic gets: each open slot's sample again.
  void Reannounce() {
    for (const auto& [k, r] : open_) (void)requests_->Write(r);
  }
  // A new incarnation: a higher epoch, slots numbered afresh (in reverse, so that they move),
  // every open request announced again.
  void Restart() {
    ++epoch_;
    uint32_t slot = static_cast<uint32_t>(open_.size());
    for (auto& [k, r] : open_) {
      r.learner_epoch = epoch_;
      r.slot = --slot;
    }
    Reannounce();
  }

  // Takes the Labels that arrived and answers each.
  void Pump() {
    while (auto s = labels_->TryTake()) {
      if (!s->ok()) continue;
      const LabelMsg& l = s->value().value;
      ++labels_received;
      if (drop_labels > 0) {
        --drop_labels;
        continue;
      }
      const Key k{l.agent_id, l.episode_uid};
      ++label_count[k];
      LabelOutcome outcome = LabelOutcome::kUnknown;  // neither waiting nor applied
      if (auto it = open_.find(k); it != open_.end()) {
        applied[k] = l.success;
        ++applied_count[k];
        LabelRequestMsg closed = it->second;
        closed.open = false;
        closed.closed_by = l.labeler_id;
        open_.erase(it);
        (void)requests_->Write(closed);
        outcome = LabelOutcome::kApplied;
      } else if (applied.count(k) != 0) {
        outcome = LabelOutcome::kDuplicate;
      }
      if (drop_acks > 0) {
        --drop_acks;
        continue;
      }
      ++acks_sent;
      (void)acks_->Write(LabelAckTo(l.labeler_id, l.agent_id, l.episode_uid, outcome, epoch_, id_));
    }
  }

  size_t open() const { return open_.size(); }
  uint64_t epoch() const { return epoch_; }
  // Forgets what was applied (bounded memory in long tests); the open requests stay.
  void ForgetApplied() {
    applied.clear();
    applied_count.clear();
    label_count.clear();
  }

  std::map<Key, bool> applied;       // episode → the label applied
  std::map<Key, int> applied_count;  // must stay 1
  std::map<Key, int> label_count;    // Labels that reached the learner (not dropped)
  long labels_received = 0, acks_sent = 0;
  int drop_labels = 0, drop_acks = 0;  // the next N are lost

 private:
  uint32_t FreeSlot() const {
    std::set<uint32_t> used;
    for (const auto& [k, r] : open_) used.insert(r.slot);
    uint32_t s = 0;
    while (used.count(s) != 0) ++s;
    return s;
  }

  Writer<LabelRequestMsg>* requests_;
  Reader<LabelMsg>* labels_;
  Writer<LabelAckMsg>* acks_;
  std::string id_;
  uint64_t epoch_ = 1;
  std::map<Key, LabelRequestMsg> open_;
};

// A fresh directory on /dev/shm when it exists (fsync is cheap there), else the temp directory.
class FastTempDir {
 public:
  FastTempDir() {
    std::random_device rd;
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    path_ = base / ("atena_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~FastTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace atena::testing
