#include "oracle_console/oracle_service.h"

#include <spdlog/spdlog.h>

#include "common/service/reject.h"
#include "oracle_console/label_link.h"

namespace atena {

using console::Clock;

Result<std::unique_ptr<OracleService>> OracleService::Create(const ScriptedOracle* oracle,
                                                             const GraphSet* graphs, const OraclePorts& ports,
                                                             const OracleServiceOptions& options) {
  console::DeskOptions d;
  d.labeler_id = options.labeler_id;
  d.grace_s = options.grace_s;
  d.resend_s = options.resend_s;
  d.history = options.history;
  d.journal_path = options.journal_path;
  ATENA_ASSIGN_OR_RETURN(auto desk, console::LabelDesk::Open(d, Clock::now()));
  std::unique_ptr<OracleService> s(new OracleService(options, ports.status));
  s->oracle_ = oracle;
  s->graphs_ = graphs;
  s->ports_ = ports;
  s->options_ = options;
  s->desk_ = std::move(desk);
  for (const auto& w : s->desk_->warnings()) spdlog::warn("oracle journal: {}", w);
  s->ports_.requests->SetNotify([p = s.get()] { p->wake_.Poke(); });
  if (s->ports_.label_acks) s->ports_.label_acks->SetNotify([p = s.get()] { p->wake_.Poke(); });
  return s;
}

OracleService::OracleService(const OracleServiceOptions& options, Writer<StatusMsg>* status)
    : heartbeat_(options.labeler_id, kRoleOracle, options.status_period_s, status) {}

OracleService::~OracleService() {
  // The readers outlive the service.
  if (ports_.requests) ports_.requests->SetNotify({});
  if (ports_.label_acks) ports_.label_acks->SetNotify({});
}

void OracleService::Schedule(const console::QueuedRequest& q, Clock::time_point now) {
  const LabelRequestMsg& r = q.request;
  const console::Key key{r.agent_id, r.episode_uid};
  const NavGraph* g = graphs_->find(r.scan);
  Trajectory t;
  t.instr_id = r.instr_id;
  t.scan = r.scan;
  t.pred_obj_id = r.pred_obj_id;
  t.start_heading = r.start_heading;
  bool ok = g != nullptr;
  for (size_t i = 0; ok && i < r.path_ids.size(); ++i) {
    const int v = g->index_of(r.path_ids[i]);
    ok = v >= 0;
    t.path.push_back(v);
  }
  auto answer = ok ? oracle_->Answer(t) : Result<OracleAnswer>(Status::NotFound("unknown scan or viewpoint"));
  if (!answer.ok()) {
    ++stats_.unknown;
    if (RejectLogDue(stats_.unknown))
      spdlog::warn("oracle: cannot answer {} (agent {}; {} so far): {}", r.instr_id, r.agent_id,
                   stats_.unknown, answer.message());
    (void)desk_->Skip(key);
    planned_[key] = {false, Clock::time_point::max()};  // never
    return;
  }
  ++stats_.requests;
  if (answer->success != answer->truth) ++stats_.flipped;
  planned_[key] = {answer->success, now + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double>(answer->latency_s))};
}

std::vector<std::pair<std::string, double>> OracleService::rejected_counters() const {
  std::vector<std::pair<std::string, double>> c;
  ports_.requests->AppendRejected(&c);
  if (ports_.label_acks) ports_.label_acks->AppendRejected(&c);
  AddRejectCounter(&c, RejectPrefix("atena/label_request") + RejectName(Reject::kUnknownId), stats_.unknown);
  return c;
}

void OracleService::PublishStatus(bool force) {
  const auto now = Clock::now();
  if (!force && !heartbeat_.Due(now)) return;  // Queue() below builds a list
  StatusCounters c{{"requests", static_cast<double>(stats_.requests)},
                   {"answered", static_cast<double>(stats_.answered)},
                   {"confirmed", static_cast<double>(stats_.confirmed)},
                   {"unconfirmed", static_cast<double>(desk_->unconfirmed())},
                   {"queue", static_cast<double>(desk_->Queue().size())}};
  for (auto& r : rejected_counters()) c.push_back(std::move(r));
  heartbeat_.Beat(now, "ok", "scripted", {}, std::move(c), true);
}

void OracleService::Poll() {
  const auto now = Clock::now();
  while (auto r = ports_.requests->TryTake()) {
    if (!r->ok()) {
      ++stats_.rejected;
      continue;
    }
    if (!r->value().disposed) desk_->OnRequest(r->value().value, now);
  }
  // Planned answers whose request left the queue (closed, or its slot taken by another episode)
  // are withdrawn; decided ones left planned_ when decided.
  for (auto it = planned_.begin(); it != planned_.end();) {
    if (desk_->Find(it->first) != nullptr) {
      ++it;
      continue;
    }
    ++stats_.withdrawn;
    it = planned_.erase(it);
  }
  for (const console::QueuedRequest* q : desk_->Queue()) {
    const console::Key key{q->request.agent_id, q->request.episode_uid};
    auto it = planned_.find(key);
    if (it == planned_.end()) {
      Schedule(*q, now);
      it = planned_.find(key);
    }
    if (it->second.at <= now && desk_->Decide(key, it->second.success, now).ok()) planned_.erase(it);
  }
  const console::LinkReport link = console::ExchangeLabels(desk_.get(), ports_, now);
  stats_.answered += link.sent;
  stats_.resent += link.resent;
  stats_.confirmed += link.applied + link.duplicate + link.unknown + link.refused + link.unacked;
  stats_.ack_duplicate += link.duplicate;
  stats_.ack_unknown += link.unknown;
  stats_.rejected += link.rejected;
  if (!link.error.empty()) spdlog::warn("oracle: {} (sent again later)", link.error);
  PublishStatus(false);
}

Result<OracleStats> RunScriptedOracle(const Dataset& ds, const std::string& split, const OracleConfig& oc,
                                      const OracleServiceOptions& options, const OraclePorts& ports,
                                      const std::atomic<bool>& stop) {
  const EpisodeSet* episodes = ds.split(split);
  if (episodes == nullptr) return Status::NotFound("oracle: no split '" + split + "' in the dataset");
  ATENA_RETURN_IF_ERROR(ValidateOracleConfig(oc));
  ScriptedOracle oracle(&ds.graphs, episodes, ds.objects_or_null(), oc);
  ATENA_ASSIGN_OR_RETURN(auto service, OracleService::Create(&oracle, &ds.graphs, ports, options));
  spdlog::info("{}: answering {} requests (flip rate {}, mean latency {} s)", options.labeler_id, split,
               oc.flip_rate, oc.latency_mean_s);
  service->Run(stop);
  OracleStats st = service->stats();
  st.rejected_by_reason = service->rejected_counters();
  return st;
}

void OracleService::Run(const std::atomic<bool>& stop) {
  PublishStatus(true);
  while (!stop.load()) {
    Poll();
    auto deadline = std::min(Clock::now() + std::chrono::milliseconds(200), desk_->NextWake());
    for (const auto& [k, p] : planned_) deadline = std::min(deadline, p.at);
    wake_.WaitUntil(deadline);
  }
  PublishStatus(true);
}

}  // namespace atena
