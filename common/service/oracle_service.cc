#include "common/service/oracle_service.h"

#include <spdlog/spdlog.h>

namespace atena {

namespace {
using Clock = std::chrono::steady_clock;
}

OracleService::OracleService(const ScriptedOracle* oracle, const GraphSet* graphs, const OraclePorts& ports,
                             const OracleServiceOptions& options)
    : oracle_(oracle), graphs_(graphs), ports_(ports), options_(options) {
  ports_.requests->SetNotify([this] { wake_.Poke(); });
}

void OracleService::Handle(const LabelRequestMsg& r) {
  const Key key{r.agent_id, r.episode_uid};
  if (answered_.count(key) || due_.count(key)) return;  // redelivered (durability): once only
  ++stats_.requests;
  const NavGraph* g = graphs_->find(r.scan);
  Trajectory t;
  t.instr_id = r.instr_id;
  t.scan = r.scan;
  t.pred_obj_id = r.pred_obj_id;
  bool ok = g != nullptr;
  for (size_t i = 0; ok && i < r.path_ids.size(); ++i) {
    const int v = g->index_of(r.path_ids[i]);
    ok = v >= 0;
    t.path.push_back(v);
  }
  auto answer = ok ? oracle_->Answer(t) : Result<OracleAnswer>(Status::Error("unknown scan or viewpoint"));
  if (!answer.ok()) {
    ++stats_.unknown;
    spdlog::warn("oracle: cannot answer {} (agent {}): {}", r.instr_id, r.agent_id, answer.message());
    answered_.insert(key);
    return;
  }
  if (answer->success != answer->truth) ++stats_.flipped;
  Due d;
  d.label.agent_id = r.agent_id;
  d.label.episode_uid = r.episode_uid;
  d.label.success = answer->success;
  d.label.labeler_id = options_.labeler_id;
  d.at = Clock::now() +
         std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(answer->latency_s));
  due_[key] = d;
}

void OracleService::PublishStatus(bool force) {
  if (ports_.status == nullptr) return;
  const auto now = Clock::now();
  if (!force && now - last_status_ < std::chrono::duration<double>(options_.status_period_s)) return;
  last_status_ = now;
  StatusMsg s;
  s.id = options_.labeler_id;
  s.role = "oracle";
  s.health = "ok";
  s.detail = "scripted";
  s.counters = {{"requests", static_cast<double>(stats_.requests)},
                {"answered", static_cast<double>(stats_.answered)},
                {"pending", static_cast<double>(due_.size())}};
  s.unix_ms = UnixMs();
  (void)ports_.status->Write(s);
}

void OracleService::Poll() {
  while (auto r = ports_.requests->TryTake()) {
    if (!r->ok()) {
      ++stats_.rejected;
      continue;
    }
    const Received<LabelRequestMsg>& rq = r->value();
    if (rq.disposed || !rq.value.open) {
      if (due_.erase(Key{rq.value.agent_id, rq.value.episode_uid})) ++stats_.withdrawn;
      continue;
    }
    Handle(rq.value);
  }
  const auto now = Clock::now();
  for (auto it = due_.begin(); it != due_.end();) {
    if (it->second.at > now) {
      ++it;
      continue;
    }
    it->second.label.decided_unix_ms = UnixMs();
    Status st = ports_.labels->Write(it->second.label);
    if (!st.ok()) {
      spdlog::warn("oracle: label for {} episode {} not sent yet: {}", it->first.first, it->first.second,
                   st.message());
      ++it;
      continue;
    }
    ++stats_.answered;
    answered_.insert(it->first);
    it = due_.erase(it);
  }
  PublishStatus(false);
}

void OracleService::Run(const std::atomic<bool>& stop) {
  PublishStatus(true);
  while (!stop.load()) {
    Poll();
    auto deadline = Clock::now() + std::chrono::milliseconds(200);
    for (const auto& [k, d] : due_) deadline = std::min(deadline, d.at);
    wake_.WaitUntil(deadline);
  }
  PublishStatus(true);
}

}  // namespace atena
