#include "oracle_console/label_desk.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace atena::console {

namespace {

std::string KeyText(const Key& k) { return k.first + "/" + std::to_string(k.second); }

uint64_t WallMs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

}  // namespace

Status ValidateDeskOptions(const DeskOptions& o) {
  if (o.labeler_id.empty()) return Status::InvalidArgument("desk options: labeler_id is empty");
  if (!std::isfinite(o.grace_s) || o.grace_s < 0 || o.grace_s > 3600)
    return Status::InvalidArgument("desk options: grace_s must be in [0, 3600] seconds, got " +
                                   std::to_string(o.grace_s));
  if (o.history < 1) return Status::InvalidArgument("desk options: history must be at least 1");
  return Status::Ok();
}

const char* EntryStateName(EntryState s) {
  switch (s) {
    case EntryState::kPending:
      return "pending";
    case EntryState::kSent:
      return "sent";
    case EntryState::kUndone:
      return "undone";
    case EntryState::kCancelled:
      return "cancelled";
  }
  return "?";
}

Result<std::unique_ptr<LabelDesk>> LabelDesk::Open(const DeskOptions& options, Clock::time_point now) {
  ATENA_RETURN_IF_ERROR(ValidateDeskOptions(options));
  std::unique_ptr<LabelDesk> desk(new LabelDesk());
  desk->options_ = options;
  if (options.journal_path.empty()) return desk;

  auto contents = ReadJournal(options.journal_path);
  if (!contents.ok()) return contents.status();
  if (!contents->damage.empty()) desk->warnings_.push_back(contents->damage);

  // The last word per key decides: decided → pending (unless undone or sent later).
  struct Replayed {
    JournalEntry decided;
    bool sent = false;
    size_t order = 0;  // journal position of the decision
  };
  std::map<Key, Replayed> live;
  size_t order = 0;
  for (const JournalEntry& e : contents->entries) {
    desk->seq_ = std::max(desk->seq_, e.seq);
    const Key key(e.agent_id, e.episode_uid);
    switch (e.kind) {
      case JournalEntry::Kind::kDecided:
        live[key] = Replayed{e, false, order++};
        break;
      case JournalEntry::Kind::kUndone: {
        auto it = live.find(key);
        if (it != live.end() && !it->second.sent) live.erase(it);
        break;
      }
      case JournalEntry::Kind::kSent: {
        auto it = live.find(key);
        if (it != live.end()) it->second.sent = true;
        break;
      }
    }
  }
  std::vector<const Replayed*> in_order;
  for (const auto& [key, r] : live) in_order.push_back(&r);
  std::sort(in_order.begin(), in_order.end(),
            [](const Replayed* a, const Replayed* b) { return a->order < b->order; });
  for (const Replayed* r : in_order) {
    DecisionEntry d;
    d.key = Key(r->decided.agent_id, r->decided.episode_uid);
    d.instr_id = r->decided.instr_id;
    d.success = r->decided.success;
    d.state = r->sent ? EntryState::kSent : EntryState::kPending;
    d.decided = now;
    d.due = now;
    d.note = r->sent ? "sent before restart" : "replayed from journal";
    desk->decisions_.push_back(std::move(d));
  }

  if (!contents->damage.empty()) {
    // The cut-off tail is kept beside the journal: if the path named the wrong file, or a disk
    // error hit the middle, nothing is destroyed.
    const std::string aside = options.journal_path + ".damaged-" + std::to_string(WallMs());
    std::error_code ec;
    std::filesystem::copy_file(options.journal_path, aside, ec);
    desk->warnings_.push_back(ec ? "could not keep a copy of the damaged journal: " + ec.message()
                                 : "the whole damaged journal was copied to " + aside);
  }
  auto writer = JournalWriter::Open(options.journal_path, contents->good_bytes);
  if (!writer.ok()) return writer.status();
  desk->journal_ = std::move(writer).value();
  return desk;
}

DecisionEntry* LabelDesk::Latest(const Key& key) {
  for (auto it = decisions_.rbegin(); it != decisions_.rend(); ++it)
    if (it->key == key) return &*it;
  return nullptr;
}

const DecisionEntry* LabelDesk::Latest(const Key& key) const {
  return const_cast<LabelDesk*>(this)->Latest(key);
}

Status LabelDesk::Append(JournalEntry::Kind kind, const DecisionEntry& e) {
  if (!journal_) return Status::Ok();
  JournalEntry j;
  j.kind = kind;
  j.seq = seq_ + 1;
  j.agent_id = e.key.first;
  j.episode_uid = e.key.second;
  j.instr_id = e.instr_id;
  j.success = e.success;
  j.unix_ms = WallMs();
  ATENA_RETURN_IF_ERROR(journal_->Append(j));
  seq_ = j.seq;
  return Status::Ok();
}

void LabelDesk::OnRequest(const LabelRequestMsg& r, Clock::time_point now) {
  const Key key(r.agent_id, r.episode_uid);
  if (r.open) {
    if (closed_.count(key) != 0) return;  // a late re-delivery of something already closed
    auto q = queue_.find(key);
    if (q != queue_.end()) {
      q->second.request = r;  // a re-delivery: refresh the contents, keep its place
      return;
    }
    if (const DecisionEntry* d = Latest(key);
        d != nullptr && (d->state == EntryState::kPending || d->state == EntryState::kSent))
      return;  // decided here already
    queue_[key] = QueuedRequest{r, now, false};
    return;
  }

  queue_.erase(key);
  skip_order_.erase(key);
  closed_[key] = now;
  DecisionEntry* d = Latest(key);
  if (d == nullptr || d->state != EntryState::kPending || r.closed_by == options_.labeler_id) return;
  // Someone else labeled it (or it timed out) while our decision waited in the outbox: it must
  // not be sent, now or after a restart.
  const Status st = Append(JournalEntry::Kind::kUndone, *d);
  if (!st.ok())
    warnings_.push_back("cancelling " + KeyText(key) +
                        " could not be journaled (a restart may resend it): " + st.message());
  d->state = EntryState::kCancelled;
  if (r.closed_by == "timeout")
    d->note = "timed out";
  else if (r.closed_by.empty())
    d->note = "closed by the learner";
  else
    d->note = "taken by " + r.closed_by;
  taken_.erase(key);
}

Status LabelDesk::Decide(const Key& key, bool success, Clock::time_point now) {
  auto q = queue_.find(key);
  if (q == queue_.end()) {
    const DecisionEntry* d = Latest(key);
    if (d != nullptr && (d->state == EntryState::kPending || d->state == EntryState::kSent))
      return Status::Error("decide " + KeyText(key) + ": already decided (" + EntryStateName(d->state) + ")");
    return Status::Error("decide " + KeyText(key) + ": no such open request in the queue");
  }
  DecisionEntry e;
  e.key = key;
  e.instr_id = q->second.request.instr_id;
  e.success = success;
  e.state = EntryState::kPending;
  e.decided = now;
  e.due = now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(options_.grace_s));
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kDecided, e).WithContext("decide " + KeyText(key)));
  taken_[key] = std::move(q->second);
  queue_.erase(q);
  skip_order_.erase(key);
  decisions_.push_back(std::move(e));
  return Status::Ok();
}

Status LabelDesk::Skip(const Key& key) {
  auto q = queue_.find(key);
  if (q == queue_.end()) return Status::Error("skip " + KeyText(key) + ": no such open request in the queue");
  q->second.skipped = true;
  skip_order_[key] = ++skips_;  // skipping again moves it behind the other skipped ones too
  return Status::Ok();
}

Result<Key> LabelDesk::Undo(Clock::time_point now) {
  auto it = std::find_if(decisions_.rbegin(), decisions_.rend(),
                         [](const DecisionEntry& e) { return e.state == EntryState::kPending; });
  if (it == decisions_.rend())
    return Status::Error("undo: no decision is pending (sent ones cannot be taken back)");
  DecisionEntry& e = *it;
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kUndone, e).WithContext("undo " + KeyText(e.key)));
  e.state = EntryState::kUndone;
  e.note = "undone";
  QueuedRequest back;
  if (auto t = taken_.find(e.key); t != taken_.end()) {
    back = std::move(t->second);
    taken_.erase(t);
  } else {
    // Replayed from the journal: the request itself was not kept; a re-delivery by the learner
    // fills in the rest (OnRequest refreshes queued requests).
    back.request.agent_id = e.key.first;
    back.request.episode_uid = e.key.second;
    back.request.instr_id = e.instr_id;
    back.request.open = true;
    back.received = now;
  }
  back.skipped = false;
  if (closed_.count(e.key) == 0) queue_[e.key] = std::move(back);
  return e.key;
}

std::vector<LabelMsg> LabelDesk::Due(Clock::time_point now) const {
  std::vector<const DecisionEntry*> due;
  for (const DecisionEntry& e : decisions_)
    if (e.state == EntryState::kPending && e.due <= now) due.push_back(&e);
  std::stable_sort(due.begin(), due.end(),
                   [](const DecisionEntry* a, const DecisionEntry* b) { return a->due < b->due; });
  std::vector<LabelMsg> out;
  out.reserve(due.size());
  for (const DecisionEntry* e : due) {
    LabelMsg m;
    m.agent_id = e->key.first;
    m.episode_uid = e->key.second;
    m.success = e->success;
    m.labeler_id = options_.labeler_id;
    m.decided_unix_ms = 0;  // the caller stamps it when sending
    out.push_back(std::move(m));
  }
  return out;
}

Status LabelDesk::MarkSent(const Key& key, Clock::time_point now) {
  DecisionEntry* e = Latest(key);
  if (e == nullptr) return Status::Error("mark sent " + KeyText(key) + ": no decision for it");
  if (e->state != EntryState::kPending)
    return Status::Error("mark sent " + KeyText(key) + ": decision is " + EntryStateName(e->state) +
                         ", not pending");
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kSent, *e).WithContext("mark sent " + KeyText(key)));
  e->state = EntryState::kSent;
  taken_.erase(key);
  ++labeled_;
  sent_times_.push_back(now);
  return Status::Ok();
}

std::vector<const QueuedRequest*> LabelDesk::Queue() const {
  std::vector<const QueuedRequest*> fresh, skipped;
  for (const auto& [key, q] : queue_) (q.skipped ? skipped : fresh).push_back(&q);
  auto key_of = [](const QueuedRequest* q) { return Key(q->request.agent_id, q->request.episode_uid); };
  std::sort(fresh.begin(), fresh.end(), [&](const QueuedRequest* a, const QueuedRequest* b) {
    if (a->received != b->received) return a->received < b->received;
    return key_of(a) < key_of(b);
  });
  auto skip_rank = [&](const QueuedRequest* q) {
    auto it = skip_order_.find(key_of(q));
    return it == skip_order_.end() ? uint64_t{0} : it->second;
  };
  std::sort(skipped.begin(), skipped.end(), [&](const QueuedRequest* a, const QueuedRequest* b) {
    const uint64_t ra = skip_rank(a), rb = skip_rank(b);
    if (ra != rb) return ra < rb;
    if (a->received != b->received) return a->received < b->received;
    return key_of(a) < key_of(b);
  });
  fresh.insert(fresh.end(), skipped.begin(), skipped.end());
  return fresh;
}

const QueuedRequest* LabelDesk::Find(const Key& key) const {
  auto it = queue_.find(key);
  return it == queue_.end() ? nullptr : &it->second;
}

std::vector<const DecisionEntry*> LabelDesk::Recent() const {
  std::vector<const DecisionEntry*> out;
  for (auto it = decisions_.rbegin(); it != decisions_.rend() && out.size() < options_.history; ++it)
    out.push_back(&*it);
  return out;
}

size_t LabelDesk::pending() const {
  return static_cast<size_t>(std::count_if(decisions_.begin(), decisions_.end(), [](const DecisionEntry& e) {
    return e.state == EntryState::kPending;
  }));
}

double LabelDesk::labels_per_minute(Clock::time_point now) const {
  if (sent_times_.empty()) return 0.0;
  const Clock::time_point window_start = now - std::chrono::seconds(60);
  const auto in_window = std::count_if(sent_times_.begin(), sent_times_.end(),
                                       [&](Clock::time_point t) { return t > window_start && t <= now; });
  const Clock::time_point first = *std::min_element(sent_times_.begin(), sent_times_.end());
  double span_s = std::chrono::duration<double>(now - first).count();
  // Less than a minute since the first send: the rate over the time so far, at least a second of
  // it (so a first label does not read as an infinite rate).
  span_s = std::clamp(span_s, 1.0, 60.0);
  return static_cast<double>(in_window) * 60.0 / span_s;
}

}  // namespace atena::console
