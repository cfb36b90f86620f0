// LearnerService's durability: the write-ahead log's appends and syncs, the snapshot it makes
// and restores (its parts: learner_snapshot.h, label_requests.h, episode_ledger.h), and the replay
// of the log at start, which runs the same Process* code as live input with nothing sent.
#include <spdlog/spdlog.h>

#include "common/service/records.h"
#include "learner/learner_service.h"
#include "learner/learner_snapshot.h"

namespace atena {

bool LearnerService::Log(WalKind kind, const std::string& body) {
  if (!journal_ || replaying_) return true;
  auto r = journal_->Append(kind, body);
  if (r.ok()) return true;
  spdlog::error("learner: journal append failed: {}; acknowledging nothing more", r.message());
  journal_failed_ = true;
  return false;
}

bool LearnerService::SyncLog() {
  if (!journal_ || replaying_ || !options_.sync_journal) return !journal_failed_;
  Status st = journal_->Sync();
  if (st.ok()) return !journal_failed_;
  spdlog::error("learner: journal sync failed: {}; acknowledging nothing more", st.message());
  journal_failed_ = true;
  return false;
}

proto::LearnerSnapshot LearnerService::MakeSnapshot() const {
  proto::LearnerSnapshot s;
  s.set_learner_id(options_.learner_id);
  s.set_epoch(stats_.epoch);
  for (const auto& [id, m] : models_) SaveModel(id, *m.core, m.seen, s.add_models());
  requests_.SaveTo(&s);
  ledger_.SaveTo(&s);
  SaveCounters(stats(), s.mutable_counters());
  return s;
}

void LearnerService::MaybeSnapshot(bool force) {
  if (!journal_ || journal_failed_ || !snapshots_exact_) return;
  if (journal_->records_since_snapshot() == 0) return;
  if (!force && journal_->records_since_snapshot() < options_.snapshot_every) return;
  proto::LearnerSnapshot s = MakeSnapshot();
  Status st = journal_->WriteSnapshot(&s);
  if (!st.ok())
    spdlog::warn("learner: snapshot failed (the log keeps growing, nothing lost): {}", st.message());
}

Status LearnerService::RestoreSnapshot(const proto::LearnerSnapshot& s) {
  const std::string what = journal_->dir() + "/snapshot.pb";
  for (const auto& ms : s.models()) {
    ATENA_ASSIGN_OR_RETURN(Model * m, ModelFor(options_.model_per_agent ? ms.model_id() : ""));
    ATENA_RETURN_IF_ERROR(RestoreModel(ms, m->core.get(), &m->seen, what));
  }
  ATENA_RETURN_IF_ERROR(requests_.RestoreFrom(s, what));
  ATENA_RETURN_IF_ERROR(ledger_.RestoreFrom(s, what));
  std::lock_guard<std::mutex> lock(stats_mu_);
  RestoreCounters(s.counters(), &stats_);
  return Status::Ok();
}

Status LearnerService::ReplayEntry(const WalEntry& e) {
  const std::string where = journal_->dir() + "/wal.log record " + std::to_string(e.seq);
  switch (e.kind) {
    case WalKind::kStart:
      return Status::Ok();
    case WalKind::kTrajectory: {
      ATENA_ASSIGN_OR_RETURN_WITH(TrajectoryMsg t, DecodeTrajectory(e.body), where);
      ProcessTrajectory(std::move(t));
      return Status::Ok();
    }
    case WalKind::kLabel: {
      ATENA_ASSIGN_OR_RETURN_WITH(LabelMsg l, DecodeLabel(e.body), where);
      if (requests_.Find(Key{l.agent_id, l.episode_uid}) == nullptr)
        return Status::Corruption(where + ": a label for an episode that is not pending");
      ProcessLabel(l);
      return Status::Ok();
    }
    case WalKind::kDuplicate:
      if (e.body.size() != 1 || (e.body[0] != 't' && e.body[0] != 'l' && e.body[0] != 'u'))
        return Status::Corruption(where + ": a duplicate record of unknown kind");
      CountDuplicate(e.body[0]);
      return Status::Ok();
    case WalKind::kTimeout: {
      ATENA_ASSIGN_OR_RETURN_WITH(LabelMsg l, DecodeLabel(e.body), where);
      ProcessTimeout(Key{l.agent_id, l.episode_uid});
      return Status::Ok();
    }
  }
  return Status::Ok();
}

Status LearnerService::Recover(const JournalRecovery& rec) {
  replaying_ = true;
  Status st = Status::Ok();
  if (rec.snapshot) st = RestoreSnapshot(*rec.snapshot);
  long replayed = 0;
  for (size_t i = 0; st.ok() && i < rec.entries.size(); ++i) {
    st = ReplayEntry(rec.entries[i]);
    ++replayed;
  }
  replaying_ = false;
  std::lock_guard<std::mutex> lock(stats_mu_);
  stats_.replayed = replayed;
  stats_.first_ms = -1;
  return st;
}

}  // namespace atena
