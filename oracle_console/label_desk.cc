#include "oracle_console/label_desk.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

namespace atena::console {

namespace {

constexpr size_t kMaxWarnings = 100;
constexpr uint64_t kMinCompactBytes = 4096;
constexpr uint64_t kMaxCompactBytes = uint64_t{1} << 30;

std::string KeyText(const Key& k) { return k.first + "/" + std::to_string(k.second); }

uint64_t WallMs() {
  return static_cast<uint64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                   std::chrono::system_clock::now().time_since_epoch())
                                   .count());
}

Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

bool Finished(EntryState s) { return s != EntryState::kPending && s != EntryState::kSent; }

// The journal's encoding of an outcome: 0 = none (no acknowledgement channel), 1 + LabelOutcome.
uint32_t OutcomeCode(std::optional<LabelOutcome> o) { return o ? 1u + static_cast<uint32_t>(*o) : 0u; }
std::optional<LabelOutcome> OutcomeOf(uint32_t code) {
  if (code == 0 || code > 1u + static_cast<uint32_t>(LabelOutcome::kRejected)) return std::nullopt;
  return static_cast<LabelOutcome>(code - 1);
}

// A closing that names who labeled it (not a timeout, not unknown).
bool OtherLabeler(const std::string& closed_by) { return !closed_by.empty() && closed_by != "timeout"; }

std::string ClosedNote(const std::string& closed_by) {
  if (closed_by == "timeout") return "timed out";
  if (closed_by.empty()) return "closed by the learner";
  return "taken by " + closed_by;
}

}  // namespace

Status ValidateDeskOptions(const DeskOptions& o) {
  if (o.labeler_id.empty()) return Status::InvalidArgument("desk options: labeler_id is empty");
  if (!std::isfinite(o.grace_s) || o.grace_s < 0 || o.grace_s > 3600)
    return Status::InvalidArgument("desk options: grace_s must be in [0, 3600] seconds, got " +
                                   std::to_string(o.grace_s));
  if (!std::isfinite(o.resend_s) || o.resend_s <= 0 || o.resend_s > 3600)
    return Status::InvalidArgument("desk options: resend_s must be in (0, 3600] seconds, got " +
                                   std::to_string(o.resend_s));
  if (o.history < 1) return Status::InvalidArgument("desk options: history must be at least 1");
  if (!std::isfinite(o.tombstone_s) || o.tombstone_s <= 0)
    return Status::InvalidArgument("desk options: tombstone_s must be > 0 seconds, got " +
                                   std::to_string(o.tombstone_s));
  if (o.max_tombstones < 1) return Status::InvalidArgument("desk options: max_tombstones must be at least 1");
  if (o.journal_compact_bytes != 0 &&
      (o.journal_compact_bytes < kMinCompactBytes || o.journal_compact_bytes > kMaxCompactBytes))
    return Status::InvalidArgument("desk options: journal_compact_bytes must be 0 (only on open) or in [" +
                                   std::to_string(kMinCompactBytes) + ", " +
                                   std::to_string(kMaxCompactBytes) + "] bytes, got " +
                                   std::to_string(o.journal_compact_bytes));
  return Status::Ok();
}

const char* EntryStateName(EntryState s) {
  switch (s) {
    case EntryState::kPending:
      return "pending";
    case EntryState::kSent:
      return "sent";
    case EntryState::kConfirmed:
      return "confirmed";
    case EntryState::kUndone:
      return "undone";
    case EntryState::kCancelled:
      return "cancelled";
  }
  return "?";
}

std::string EntryText(const DecisionEntry& e) {
  std::string what;
  switch (e.state) {
    case EntryState::kPending:
      what = "pending, undo with u";
      break;
    case EntryState::kSent:
      what = "sent, waiting for learner";
      break;
    case EntryState::kConfirmed:
      if (!e.outcome)
        what = "sent (no confirmation channel)";
      else if (*e.outcome == LabelOutcome::kApplied)
        what = "confirmed";
      else if (*e.outcome == LabelOutcome::kDuplicate && e.kept_ours)
        what = "confirmed";
      else if (*e.outcome == LabelOutcome::kDuplicate)
        what = OtherLabeler(e.closed_by) ? "taken by " + e.closed_by : "taken by another console";
      else if (*e.outcome == LabelOutcome::kRejected)
        what = "refused by the learner";
      else
        what = "learner did not know it";
      break;
    case EntryState::kUndone:
    case EntryState::kCancelled:
      what = EntryStateName(e.state);
      break;
  }
  // The note adds to what the state says, never repeats it ("undone", not "undone (undone)").
  if (!e.note.empty() && what.find(e.note) == std::string::npos) what += " (" + e.note + ")";
  return what;
}

Result<std::unique_ptr<LabelDesk>> LabelDesk::Open(const DeskOptions& options, Clock::time_point now) {
  ATENA_RETURN_IF_ERROR(ValidateDeskOptions(options));
  std::unique_ptr<LabelDesk> desk(new LabelDesk());
  desk->options_ = options;
  if (options.journal_path.empty()) return desk;
  // Locked before it is read: a second process with this journal must not replay what the
  // first is still sending.
  ATENA_ASSIGN_OR_RETURN(auto writer, JournalWriter::Lock(options.journal_path));
  desk->journal_ = std::move(writer);
  ATENA_RETURN_IF_ERROR(desk->Replay(now));
  return desk;
}

DigestLimits LabelDesk::Limits() const {
  return DigestLimits{options_.history, options_.max_tombstones,
                      static_cast<uint64_t>(options_.tombstone_s * 1000)};
}

Status LabelDesk::Replay(Clock::time_point now) {
  // Only what is not finished stays: decisions awaiting their confirmation, plus the newest
  // `history` finished ones (for the screen) and the recent confirmations (as tombstones).
  digest_.emplace(Limits());
  auto scan = ScanJournal(options_.journal_path, [&](const JournalEntry& e) { digest_->Add(e); });
  if (!scan.ok()) return scan.status();
  seq_ = digest_->max_seq();
  const uint64_t wall = WallMs();

  std::vector<std::pair<uint64_t, DecisionEntry>> in_order;
  for (const JournalDigest::Open* o : digest_->open()) {
    DecisionEntry d;
    d.key = Key(o->decided.agent_id, o->decided.episode_uid);
    d.instr_id = o->decided.instr_id;
    d.success = o->decided.success;
    d.decided = now;
    d.due = now;
    if (o->sent) {
      // Maybe written, maybe not, maybe lost with its acknowledgement: written again at once.
      d.state = EntryState::kSent;
      d.sent_before_restart = true;
      d.resend_now = true;
      d.last_sent = now;
      d.note = "from before restart";
    } else {
      d.state = EntryState::kPending;
      d.note = "replayed from journal";
    }
    in_order.emplace_back(o->position, std::move(d));
  }
  for (const JournalDigest::Finished& f : digest_->Kept(wall)) {
    const Key key(f.record.agent_id, f.record.episode_uid);
    if (f.tombstone) Bury(key, f.record.learner_epoch, now);
    if (!f.shown) continue;
    DecisionEntry d;
    d.key = key;
    d.instr_id = f.record.instr_id;
    d.success = f.record.success;
    d.state =
        f.record.kind == JournalEntry::Kind::kConfirmed ? EntryState::kConfirmed : EntryState::kCancelled;
    d.decided = now;
    d.due = now;
    d.outcome = OutcomeOf(f.record.outcome);
    d.note = "before restart";
    in_order.emplace_back(f.position, std::move(d));
  }
  std::sort(in_order.begin(), in_order.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [o, d] : in_order) decisions_.push_back(std::move(d));

  if (journal_->removed_temp())
    Warn("removed " + JournalWriter::TempPath(options_.journal_path) +
         ", an unfinished compaction (the journal itself was complete)");
  if (!scan->damage.empty()) {
    Warn(scan->damage);
    // The cut-off tail is kept beside the journal: if the path named the wrong file, or a disk
    // error hit the middle, nothing is destroyed.
    const std::string aside = options_.journal_path + ".damaged-" + std::to_string(WallMs());
    std::error_code ec;
    std::filesystem::copy_file(options_.journal_path, aside, ec);
    Warn(ec ? "could not keep a copy of the damaged journal: " + ec.message()
            : "the whole damaged journal was copied to " + aside);
  }
  // A restart is the natural time to drop what is finished; a damaged tail goes with it.
  if (digest_->Compacted(wall).size() < scan->records || !scan->damage.empty()) {
    const uint64_t rewrites = journal_->rewrites();
    const Status st = Compact(wall);
    if (!st.ok()) Warn(st.message());
    if (journal_->rewrites() != rewrites) return Status::Ok();  // the new file is the journal
  }
  return journal_->CutTail(scan->good_bytes);
}

Status LabelDesk::Compact(uint64_t wall_ms) {
  const auto t0 = Clock::now();
  const std::vector<JournalEntry> records = digest_->Compacted(wall_ms);
  const uint64_t before = journal_->size();
  const uint64_t rewrites = journal_->rewrites();
  const Status st = journal_->Rewrite(records, options_.rewrite_hook);
  if (journal_->rewrites() == rewrites) {
    compacted_bytes_ = before;  // not again before the journal doubles
    return st;
  }
  // Renamed into place (even if its directory could not be synced, see Rewrite): it is the journal.
  digest_->Forget(wall_ms);
  if (!records.empty()) seq_ = std::max(seq_, records.back().seq);
  compacted_bytes_ = journal_->size();
  ++journal_stats_.compactions;
  journal_stats_.last_before_bytes = before;
  journal_stats_.last_after_bytes = journal_->size();
  journal_stats_.last_records = records.size();
  journal_stats_.last_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  return st;
}

void LabelDesk::MaybeCompact() {
  // Past the threshold, and twice what the last compaction left: a journal whose open decisions
  // alone pass the threshold is not rewritten at every append.
  const uint64_t size = journal_->size();
  if (options_.journal_compact_bytes == 0 || size < options_.journal_compact_bytes ||
      size < 2 * compacted_bytes_)
    return;
  const Status st = Compact(WallMs());
  if (!st.ok()) Warn(st.message());
}

DecisionEntry* LabelDesk::Latest(const Key& key) {
  for (auto it = decisions_.rbegin(); it != decisions_.rend(); ++it)
    if (it->key == key) return &*it;
  return nullptr;
}

const DecisionEntry* LabelDesk::Latest(const Key& key) const {
  return const_cast<LabelDesk*>(this)->Latest(key);
}

Status LabelDesk::Append(JournalEntry::Kind kind, const DecisionEntry& e, uint32_t outcome, uint64_t epoch) {
  if (!journal_) return Status::Ok();
  JournalEntry j;
  j.kind = kind;
  j.seq = seq_ + 1;
  j.agent_id = e.key.first;
  j.episode_uid = e.key.second;
  j.instr_id = e.instr_id;
  j.success = e.success;
  j.unix_ms = WallMs();
  j.outcome = outcome;
  j.learner_epoch = epoch;
  ATENA_RETURN_IF_ERROR(journal_->Append(j));
  seq_ = j.seq;
  digest_->Add(j);
  MaybeCompact();  // after the record is durable: the caller acts on it whatever the compaction does
  return Status::Ok();
}

void LabelDesk::Warn(std::string w) {
  if (warnings_.size() < kMaxWarnings)
    warnings_.push_back(std::move(w));
  else
    ++warnings_dropped_;
}

void LabelDesk::NoteEpoch(const std::string& learner_id, uint64_t epoch) {
  if (learner_id.empty()) return;
  auto [it, fresh] = learner_epoch_.try_emplace(learner_id, epoch);
  if (!fresh) {
    if (epoch <= it->second) return;
    it->second = epoch;
  }
  // A learner we had not heard of, or one restarted: it may not have what was sent before.
  for (DecisionEntry& d : decisions_)
    if (d.state == EntryState::kSent) d.resend_now = true;
}

void LabelDesk::Bury(const Key& key, uint64_t epoch, Clock::time_point now) {
  auto [it, fresh] = closed_.try_emplace(key, Tombstone{now, epoch});
  if (!fresh) {
    // Closed and then confirmed (or closed twice): one tombstone, kept from the first time.
    it->second.epoch = std::max(it->second.epoch, epoch);
    return;
  }
  closed_order_.emplace_back(now, key);
}

void LabelDesk::Prune(Clock::time_point now) {
  const Clock::time_point horizon = now - Seconds(options_.tombstone_s);
  while (!closed_order_.empty() &&
         (closed_order_.front().first < horizon || closed_order_.size() > options_.max_tombstones)) {
    const auto [at, key] = closed_order_.front();
    closed_order_.pop_front();
    auto it = closed_.find(key);
    if (it != closed_.end() && it->second.at == at) closed_.erase(it);  // else buried again later
  }
  size_t finished = static_cast<size_t>(std::count_if(
      decisions_.begin(), decisions_.end(), [](const DecisionEntry& d) { return Finished(d.state); }));
  for (auto it = decisions_.begin(); it != decisions_.end() && finished > options_.history;) {
    if (Finished(it->state)) {
      it = decisions_.erase(it);
      --finished;
    } else {
      ++it;
    }
  }
  while (!confirm_times_.empty() && confirm_times_.front() <= now - std::chrono::seconds(60))
    confirm_times_.pop_front();
}

void LabelDesk::Close(const Key& key, const std::string& closed_by, uint64_t epoch, Clock::time_point now) {
  queue_.erase(key);
  skip_order_.erase(key);
  Bury(key, epoch, now);
  DecisionEntry* d = Latest(key);
  if (d != nullptr && d->state == EntryState::kSent && !closed_by.empty()) d->closed_by = closed_by;
  if (d != nullptr && d->state == EntryState::kPending && closed_by != options_.labeler_id) {
    // Someone else labeled it (or it timed out) while our decision waited in the outbox: it must
    // not be sent, now or after a restart.
    const Status st = Append(JournalEntry::Kind::kCancelled, *d, 0, epoch);
    if (!st.ok())
      Warn("cancelling " + KeyText(key) +
           " could not be journaled (a restart may resend it): " + st.message());
    d->state = EntryState::kCancelled;
    d->note = ClosedNote(closed_by);
    taken_.erase(key);
  }
  Prune(now);
}

void LabelDesk::OnRequest(const LabelRequestMsg& r, Clock::time_point now) {
  NoteEpoch(r.learner_id, r.learner_epoch);
  const Key key(r.agent_id, r.episode_uid);
  if (auto t = closed_.find(key); t != closed_.end()) {
    // Closed before: a late re-delivery (ignored, and it says nothing about the slot now), or
    // re-opened by a later incarnation of the learner (new again).
    if (r.learner_epoch <= t->second.epoch) return;
    if (r.open) closed_.erase(t);
  }
  const SlotKey slot(r.learner_id, r.slot);
  if (auto s = slots_.find(slot); s != slots_.end() && s->second.key != key) {
    // The learner reused the slot, so the request it held is closed (its closing sample may
    // never reach us: the slot's history keeps only the newest). A restarted learner numbers
    // its slots afresh and may still hold that request under another slot: then it only leaves
    // the queue until it is announced again, and a decision for it is kept.
    const SlotUse prev = s->second;
    slots_.erase(s);
    if (r.learner_epoch > prev.epoch) {
      queue_.erase(prev.key);
      skip_order_.erase(prev.key);
    } else {
      Close(prev.key, "", prev.epoch, now);
    }
  }
  if (!r.open) {
    if (auto s = slots_.find(slot); s != slots_.end() && s->second.key == key) slots_.erase(s);
    Close(key, r.closed_by, r.learner_epoch, now);
    return;
  }
  slots_[slot] = SlotUse{key, r.learner_epoch};
  auto q = queue_.find(key);
  if (q != queue_.end()) {
    q->second.request = r;  // a re-delivery: refresh the contents, keep its place
    return;
  }
  if (const DecisionEntry* d = Latest(key);
      d != nullptr && (d->state == EntryState::kPending || d->state == EntryState::kSent))
    return;  // decided here already
  queue_[key] = QueuedRequest{r, now, false};
}

void LabelDesk::Confirm(DecisionEntry* e, std::optional<LabelOutcome> outcome, Clock::time_point now) {
  e->state = EntryState::kConfirmed;
  e->outcome = outcome;
  e->resend_now = false;
  if (!outcome) {
    e->note.clear();
  } else if (*outcome == LabelOutcome::kApplied) {
    e->note.clear();
  } else if (*outcome == LabelOutcome::kDuplicate) {
    // The learner does not say whose label it kept; what the request's closing said does.
    e->kept_ours = e->closed_by == options_.labeler_id;
    if (e->kept_ours)
      e->note = "applied from an earlier send";
    else if (OtherLabeler(e->closed_by))
      e->note.clear();  // the state's text names them
    else if (e->sends > 1 || e->sent_before_restart)
      e->note = "or an earlier send of ours";
    else
      e->note.clear();
  } else if (*outcome == LabelOutcome::kRejected) {
    e->note = "gold checks put this labeler below threshold";
  } else {
    e->note = "timed out or never requested";
  }
  taken_.erase(e->key);
  ++labeled_;
  confirm_times_.push_back(now);
  if (!first_confirm_) first_confirm_ = now;
}

std::optional<LabelOutcome> LabelDesk::OnAck(const LabelAckMsg& a, Clock::time_point now) {
  NoteEpoch(a.learner_id, a.learner_epoch);
  if (a.labeler_id != options_.labeler_id) return std::nullopt;
  const Key key(a.agent_id, a.episode_uid);
  DecisionEntry* d = Latest(key);
  if (d == nullptr || d->state != EntryState::kSent) return std::nullopt;  // a repeat, or not ours
  const Status st = Append(JournalEntry::Kind::kConfirmed, *d, OutcomeCode(a.outcome), a.learner_epoch);
  if (!st.ok()) {
    Warn("confirming " + KeyText(key) + " could not be journaled (it is sent again): " + st.message());
    return std::nullopt;
  }
  Confirm(d, a.outcome, now);
  Bury(key, a.learner_epoch, now);
  Prune(now);
  return a.outcome;
}

Status LabelDesk::ConfirmUnacked(const Key& key, Clock::time_point now) {
  DecisionEntry* d = Latest(key);
  if (d == nullptr || d->state != EntryState::kSent)
    return Status::FailedPrecondition("confirm " + KeyText(key) + ": no sent decision for it");
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kConfirmed, *d).WithContext("confirm " + KeyText(key)));
  Confirm(d, std::nullopt, now);
  Prune(now);
  return Status::Ok();
}

Status LabelDesk::Decide(const Key& key, bool success, Clock::time_point now) {
  auto q = queue_.find(key);
  if (q == queue_.end()) {
    const DecisionEntry* d = Latest(key);
    if (d != nullptr && (d->state == EntryState::kPending || d->state == EntryState::kSent))
      return Status::FailedPrecondition("decide " + KeyText(key) + ": already decided (" +
                                        EntryStateName(d->state) + ")");
    return Status::NotFound("decide " + KeyText(key) + ": no such open request in the queue");
  }
  DecisionEntry e;
  e.key = key;
  e.instr_id = q->second.request.instr_id;
  e.success = success;
  e.state = EntryState::kPending;
  e.decided = now;
  e.due = now + Seconds(options_.grace_s);
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kDecided, e).WithContext("decide " + KeyText(key)));
  taken_[key] = std::move(q->second);
  queue_.erase(q);
  skip_order_.erase(key);
  decisions_.push_back(std::move(e));
  Prune(now);
  return Status::Ok();
}

Status LabelDesk::Skip(const Key& key) {
  auto q = queue_.find(key);
  if (q == queue_.end())
    return Status::NotFound("skip " + KeyText(key) + ": no such open request in the queue");
  q->second.skipped = true;
  skip_order_[key] = ++skips_;  // skipping again moves it behind the other skipped ones too
  return Status::Ok();
}

Result<Key> LabelDesk::Undo(Clock::time_point now) {
  auto it = std::find_if(decisions_.rbegin(), decisions_.rend(),
                         [](const DecisionEntry& e) { return e.state == EntryState::kPending; });
  if (it == decisions_.rend())
    return Status::FailedPrecondition("undo: no decision is pending (sent ones cannot be taken back)");
  DecisionEntry& e = *it;
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kUndone, e).WithContext("undo " + KeyText(e.key)));
  e.state = EntryState::kUndone;
  e.note.clear();  // the state says it
  const Key key = e.key;
  QueuedRequest back;
  if (auto t = taken_.find(key); t != taken_.end()) {
    back = std::move(t->second);
    taken_.erase(t);
  } else {
    // Replayed from the journal: the request itself was not kept; a re-delivery by the learner
    // fills in the rest (OnRequest refreshes queued requests).
    back.request.agent_id = key.first;
    back.request.episode_uid = key.second;
    back.request.instr_id = e.instr_id;
    back.request.open = true;
    back.received = now;
  }
  back.skipped = false;
  if (closed_.count(key) == 0) queue_[key] = std::move(back);
  Prune(now);  // may drop `e`
  return key;
}

LabelMsg LabelDesk::ToLabel(const DecisionEntry& e) const {
  LabelMsg m;
  m.agent_id = e.key.first;
  m.episode_uid = e.key.second;
  m.success = e.success;
  m.labeler_id = options_.labeler_id;
  m.decided_unix_ms = 0;  // the caller stamps it when sending
  return m;
}

std::vector<LabelMsg> LabelDesk::Due(Clock::time_point now) const {
  std::vector<const DecisionEntry*> due;
  for (const DecisionEntry& e : decisions_)
    if (e.state == EntryState::kPending && e.due <= now) due.push_back(&e);
  std::stable_sort(due.begin(), due.end(),
                   [](const DecisionEntry* a, const DecisionEntry* b) { return a->due < b->due; });
  std::vector<LabelMsg> out;
  out.reserve(due.size());
  for (const DecisionEntry* e : due) out.push_back(ToLabel(*e));
  return out;
}

Status LabelDesk::MarkSent(const Key& key, Clock::time_point now) {
  DecisionEntry* e = Latest(key);
  if (e == nullptr) return Status::NotFound("mark sent " + KeyText(key) + ": no decision for it");
  if (e->state != EntryState::kPending)
    return Status::FailedPrecondition("mark sent " + KeyText(key) + ": decision is " +
                                      EntryStateName(e->state) + ", not pending");
  ATENA_RETURN_IF_ERROR(Append(JournalEntry::Kind::kSent, *e).WithContext("mark sent " + KeyText(key)));
  e->state = EntryState::kSent;
  e->sends = 1;
  e->last_sent = now;
  e->resend_now = false;
  taken_.erase(key);
  return Status::Ok();
}

std::vector<LabelMsg> LabelDesk::TakeResends(Clock::time_point now) {
  const Clock::duration period = Seconds(options_.resend_s);
  std::vector<DecisionEntry*> due;
  for (DecisionEntry& e : decisions_)
    if (e.state == EntryState::kSent && (e.resend_now || e.last_sent + period <= now)) due.push_back(&e);
  std::stable_sort(due.begin(), due.end(), [](const DecisionEntry* a, const DecisionEntry* b) {
    return a->last_sent < b->last_sent;
  });
  std::vector<LabelMsg> out;
  out.reserve(due.size());
  for (DecisionEntry* e : due) {
    ++e->sends;
    e->last_sent = now;
    e->resend_now = false;
    out.push_back(ToLabel(*e));
  }
  return out;
}

Clock::time_point LabelDesk::NextWake() const {
  Clock::time_point next = Clock::time_point::max();
  const Clock::duration period = Seconds(options_.resend_s);
  for (const DecisionEntry& e : decisions_) {
    if (e.state == EntryState::kPending) next = std::min(next, e.due);
    if (e.state == EntryState::kSent)
      next = std::min(next, e.resend_now ? e.last_sent : e.last_sent + period);
  }
  return next;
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

size_t LabelDesk::unconfirmed() const {
  return static_cast<size_t>(std::count_if(decisions_.begin(), decisions_.end(), [](const DecisionEntry& e) {
    return e.state == EntryState::kSent;
  }));
}

double LabelDesk::labels_per_minute(Clock::time_point now) const {
  if (!first_confirm_) return 0.0;
  const Clock::time_point window_start = now - std::chrono::seconds(60);
  const auto in_window = std::count_if(confirm_times_.begin(), confirm_times_.end(),
                                       [&](Clock::time_point t) { return t > window_start && t <= now; });
  double span_s = std::chrono::duration<double>(now - *first_confirm_).count();
  // Less than a minute since the first confirmation: the rate over the time so far, at least a
  // second of it (so a first label does not read as an infinite rate).
  span_s = std::clamp(span_s, 1.0, 60.0);
  return static_cast<double>(in_window) * 60.0 / span_s;
}

DeskSizes LabelDesk::sizes() const {
  DeskSizes s;
  s.queue = queue_.size();
  s.decisions = decisions_.size();
  s.tombstones = closed_.size();
  s.tombstone_order = closed_order_.size();
  s.taken = taken_.size();
  s.skip_order = skip_order_.size();
  s.slots = slots_.size();
  s.learners = learner_epoch_.size();
  s.confirm_times = confirm_times_.size();
  s.warnings = warnings_.size();
  s.journal_digest = digest_ ? digest_->size() : 0;
  return s;
}

}  // namespace atena::console
