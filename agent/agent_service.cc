#include "agent/agent_service.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <optional>
#include <thread>

#include "common/memory/memory_codec.h"
#include "common/service/retry.h"
#include "common/service/wakeup.h"

namespace atena {

namespace {
using Clock = std::chrono::steady_clock;
double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}
// This thread's time on a CPU and waiting in a run queue, in ms (Linux schedstat); what is left of
// a wall-time gap is time the thread could not run at all: blocked. Empty where unreadable.
struct SchedMs {
  double run = 0, queued = 0;
};
std::optional<SchedMs> ThreadSched() {
  std::ifstream f("/proc/thread-self/schedstat");
  unsigned long long run = 0, queued = 0;
  if (!(f >> run >> queued)) return std::nullopt;
  return SchedMs{static_cast<double>(run) / 1e6, static_cast<double>(queued) / 1e6};
}
Clock::duration Seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}
}  // namespace

Status ValidateAgentOptions(const AgentOptions& o) {
  if (o.agent_id.empty()) return Status::InvalidArgument("agent id must not be empty");
  if (o.model_id.empty()) return Status::InvalidArgument("model id must not be empty");
  if (!(o.sync_timeout_s > 0)) return Status::InvalidArgument("sync timeout must be > 0 seconds");
  if (!(o.status_period_s > 0)) return Status::InvalidArgument("status period must be > 0 seconds");
  if (!(o.publish_timeout_s > 0)) return Status::InvalidArgument("publish timeout must be > 0 seconds");
  if (o.max_backlog < 1) return Status::InvalidArgument("max backlog must be >= 1");
  if (!(o.drain_timeout_s >= 0)) return Status::InvalidArgument("drain timeout must be >= 0 seconds");
  if (!(o.resend_s > 0)) return Status::InvalidArgument("resend interval must be > 0 seconds");
  if (!(o.unique_check_s >= 0)) return Status::InvalidArgument("unique-id check must be >= 0 seconds");
  if (o.memory != memory::MemoryMode::kOff) ATENA_RETURN_IF_ERROR(memory::ValidateBounds(o.memory_bounds));
  if (o.max_peer_writers < 1) return Status::InvalidArgument("max peer writers must be >= 1");
  return Status::Ok();
}

AgentService::AgentService(AgentCore* core, const GraphSet* graphs, const AgentPorts& ports,
                           const AgentOptions& options, AgentOutbox* outbox)
    : core_(core),
      graphs_(graphs),
      ports_(ports),
      options_(options),
      outbox_(outbox),
      heartbeat_(options.agent_id, kRoleAgent, options.status_period_s, ports.status) {
  // Both readers are emptied as samples arrive (common/service/reader_pump.h): their histories are
  // shared with any peer that writes on this agent's instances.
  const std::string id = options_.agent_id;
  const uint32_t run = outbox_->run_id();
  ack_pump_ = std::make_unique<ReaderPump<AckMsg>>(
      ports.acks, "atena/ack", kMaxQueuedAcks, [this, id, run](const AckMsg& a, Reject*) {
        if (a.agent_id != id) return false;  // another agent's
        if (static_cast<uint32_t>(a.episode_uid >> 32) == run) return true;
        // Another run of this agent id (an older one, or a process refused at start), or a peer's
        // invention: it must not move the learner epoch (that resends everything).
        ack_rejects_.Add(Reject::kUnknownId);
        const long n = ack_rejects_.Get(Reject::kUnknownId);
        if (RejectLogDue(n))
          spdlog::warn("{}: ack for episode {:#x}, which this run never sent ({} so far)", id, a.episode_uid,
                       n);
        return false;
      });
  // Only sets this network can take wait in the pump's queue: well-formed sets that do not fit it
  // (a broken or hostile peer's, by the thousand) would push the learner's out. Counted as shape.
  std::map<std::string, std::pair<long, long>> dims;
  const auto& params = core_->policy().params();
  for (int i = 0; i < params.size(); ++i)
    dims[params.at(i).name] = {static_cast<long>(params.at(i).value.rows()),
                               static_cast<long>(params.at(i).value.cols())};
  weights_pump_ = std::make_unique<ReaderPump<WeightsMsg>>(
      ports.weights, "atena/weights", kMaxQueuedWeights,
      [this, id, dims = std::move(dims)](const WeightsMsg& w, Reject*) {
        std::string wrong;
        if (w.weights.names.size() != w.weights.values.size()) wrong = "names and tensors differ in count";
        for (size_t i = 0; wrong.empty() && i < w.weights.names.size(); ++i) {
          auto it = dims.find(w.weights.names[i]);
          if (it == dims.end())
            wrong = "unknown tensor " + w.weights.names[i];
          else if (it->second.first != static_cast<long>(w.weights.values[i].rows()) ||
                   it->second.second != static_cast<long>(w.weights.values[i].cols()))
            wrong = "tensor " + w.weights.names[i] + " has the wrong shape";
        }
        if (wrong.empty()) return true;
        weights_misfit_.fetch_add(1, std::memory_order_relaxed);
        weights_rejects_.Add(Reject::kShape);
        if (RejectLogDue(weights_rejects_.Get(Reject::kShape)))
          spdlog::warn("{}: rejected weights v{} of model {}: {}", options_.agent_id, w.weights.version,
                       w.model_id, wrong);
        return false;
      });
  ports_.acks = ack_pump_.get();
  ports_.weights = weights_pump_.get();
  ports_.weights->SetNotify([this] { wake_.Poke(); });
  ports_.acks->SetNotify([this] { wake_.Poke(); });
  if (options_.memory != memory::MemoryMode::kOff) {
    memory_ = std::make_unique<memory::MemoryStore>(options_.agent_id, options_.memory,
                                                    options_.memory_bounds, options_.max_peer_writers);
    for (const auto& [scan, m] : outbox_->recovered_memory()) {
      stats_.memory_restored_viewpoints += static_cast<long>(m.visited().size());
      memory_->RestoreOwn(m);
    }
    memory_ignored_.insert(options_.memory_ignore_writers.begin(), options_.memory_ignore_writers.end());
  }
  // Quiet is counted from the start: before the first ack nothing has had time to be answered.
  last_ack_ns_ = Clock::now().time_since_epoch().count();
  sender_ = std::thread([this] { SenderLoop(); });
  // Only durable trajectories are published: the outbox reports each once its sync returned.
  outbox_->SetOnDurable([this](const std::vector<uint64_t>& uids) { Enqueue(uids); });
}

AgentService::~AgentService() {
  outbox_->SetOnDurable({});  // the outbox outlives the service
  {
    std::lock_guard<std::mutex> lock(mu_);
    sender_stop_ = true;
  }
  sender_abort_ = true;
  cv_.notify_all();
  sender_.join();
  // The readers outlive the service: stop them from poking a destroyed Wakeup, and the pumps'
  // threads before the counters their filter uses.
  ports_.weights->SetNotify({});
  ports_.acks->SetNotify({});
  ack_pump_.reset();
  weights_pump_.reset();
}

void AgentService::Enqueue(const std::vector<uint64_t>& uids) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (uint64_t u : uids) send_q_.push_back(u);
  }
  cv_.notify_all();
}

void AgentService::SenderLoop() {
  for (;;) {
    std::shared_ptr<const TrajectoryMsg> found;
    {
      std::unique_lock<std::mutex> lock(mu_);
      if (!cv_.wait_for(lock, std::chrono::seconds(1), [&] { return sender_stop_ || !send_q_.empty(); })) {
        MaybeProbe(lock);
        continue;
      }
      if (sender_stop_) return;
      const uint64_t uid = send_q_.front();
      send_q_.pop_front();
      lock.unlock();
      PublishMemoryFor(uid);  // its episode is durable now: the state that includes it may go out
      lock.lock();
      // Null when acknowledged meanwhile, or not yet durable (then OnDurable queues it again).
      found = outbox_->FindDurable(uid);
      if (found == nullptr) continue;
    }
    TrajectoryMsg m = *found;
    m.sent_ns = static_cast<uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
    {
      // Before the write: its ack may be taken before the write returns. A resend keeps the
      // first send's time.
      std::lock_guard<std::mutex> lock(mu_);
      if (outbox_->IsUnacked(m.episode_uid)) sent_at_.emplace(m.episode_uid, Clock::now());
    }
    // A full writer (learner behind) or none matched: keep trying, the sample stays in the outbox
    // either way. Only shutdown ends the attempt; a new epoch re-queues it if it was lost.
    for (;;) {
      RetryOptions ro;
      ro.timeout_s = options_.publish_timeout_s;
      ro.stop = &sender_abort_;
      ro.what = options_.agent_id + ": trajectory " + m.traj.instr_id;
      long retries = 0;
      Status st = ports_.trajectories->matched() > 0 ? WriteWithRetry(ports_.trajectories, m, ro, &retries)
                                                     : Status::Unavailable("no learner");
      publish_retries_ += retries;
      if (st.ok()) {
        ++sent_;
        break;
      }
      if (sender_abort_.load()) return;
      // No learner: what is written now would reach nobody (volatile). Wait for one (this
      // sample first: order is kept); if it was acknowledged meanwhile, it is done.
      while (ports_.trajectories->matched() == 0 && !sender_abort_.load()) {
        {
          std::lock_guard<std::mutex> lock(mu_);
          if (!outbox_->IsUnacked(m.episode_uid)) break;
          unsent_.insert(m.episode_uid);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      {
        std::lock_guard<std::mutex> lock(mu_);
        if (!outbox_->IsUnacked(m.episode_uid)) break;
        unsent_.erase(m.episode_uid);
      }
    }
  }
}

void AgentService::MaybeProbe(std::unique_lock<std::mutex>& lock) {
  constexpr size_t kProbeBatch = 64;  // bounds what a learner that is merely slow gets twice
  if (outbox_->unacked() == 0 || ports_.trajectories->matched() == 0) return;
  const auto now = Clock::now();
  // Quiet long enough: resend_s, or four times the learner's usual answer time if that is longer.
  const auto quiet = std::max(Seconds(options_.resend_s),
                              std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double, std::nano>(4 * ack_latency_ns_)));
  const Clock::time_point last_ack{Clock::duration(last_ack_ns_.load())};
  if (now - last_ack < quiet || now - last_probe_ < quiet) return;
  last_probe_ = now;
  std::vector<uint64_t> oldest = outbox_->Unacked();
  if (oldest.empty()) return;
  std::sort(oldest.begin(), oldest.end());  // uids of one run grow with the episode index
  if (oldest.size() > kProbeBatch) oldest.resize(kProbeBatch);
  for (uint64_t u : oldest) send_q_.push_back(u);
  probed_ += static_cast<long>(oldest.size());
  lock.unlock();
  spdlog::info("{}: no ack for {} s with {} trajectories unacknowledged; sending the oldest {} again",
               options_.agent_id, options_.resend_s, outbox_->unacked(), oldest.size());
  lock.lock();
}

void AgentService::OnEpoch(uint64_t epoch) {
  if (epoch <= epoch_seen_) return;
  const bool first = epoch_seen_ == 0;
  epoch_seen_ = epoch;
  std::vector<uint64_t> again;
  {
    // The first learner this process hears of: what went out while it was matched reached it;
    // only what found nobody (and a resumed run's leftovers) goes again. A later epoch is a
    // restarted or replacement learner: everything unacknowledged goes again.
    std::lock_guard<std::mutex> lock(mu_);
    for (uint64_t uid : outbox_->Unacked())
      if (!first || unsent_.count(uid) || outbox_->resumed()) again.push_back(uid);
    unsent_.clear();
    if (!first) send_q_.clear();
  }
  if (again.empty()) return;
  if (!first || stats_.episodes > 0 || outbox_->resumed())
    spdlog::info("{}: learner epoch {}: sending {} unacknowledged trajectories again", options_.agent_id,
                 epoch, again.size());
  stats_.resent += static_cast<long>(again.size());
  Enqueue(again);  // a copy already queued is skipped by the sender once acknowledged
}

bool AgentService::HaveWeights(uint64_t epoch, uint64_t version) const {
  return weights_epoch_ > epoch || (weights_epoch_ == epoch && core_->version() >= version);
}

void AgentService::DrainWeights() {
  auto newer = [](const WeightsMsg& a, const WeightsMsg& b) {
    return a.epoch != b.epoch ? a.epoch > b.epoch : a.weights.version > b.weights.version;
  };
  // The newest few sets of this agent's model, newest first: one that does not fit the model (a
  // broken or hostile peer's) must not hide a good one that arrived with it.
  constexpr size_t kCandidates = 4;
  std::vector<WeightsMsg> mine;
  auto offer = [&](WeightsMsg&& w) {
    auto at = std::find_if(mine.begin(), mine.end(), [&](const WeightsMsg& m) { return newer(w, m); });
    if (at == mine.end() && mine.size() >= kCandidates) return;
    mine.insert(at, std::move(w));
    if (mine.size() > kCandidates) mine.pop_back();
  };
  // Weights of another model are kept (newest per model, a few models): the ack that moves this
  // agent to that model (one model per agent) may be read after them.
  if (auto it = other_weights_.find(options_.model_id); it != other_weights_.end()) {
    offer(std::move(it->second));
    other_weights_.erase(it);
  }
  while (auto r = ports_.weights->TryTake()) {
    if (!r->ok()) {
      ++stats_.weights_rejected;
      continue;
    }
    Received<WeightsMsg>& w = r->value();
    if (w.disposed) continue;
    if (w.value.model_id != options_.model_id) {
      auto kept = other_weights_.find(w.value.model_id);
      if (kept == other_weights_.end()) {
        constexpr size_t kOtherModels = 4;
        if (other_weights_.size() >= kOtherModels) other_weights_.erase(other_weights_.begin());
        other_weights_.emplace(w.value.model_id, std::move(w.value));
      } else if (newer(w.value, kept->second)) {
        kept->second = std::move(w.value);
      }
      continue;
    }
    offer(std::move(w.value));
  }
  for (WeightsMsg& newest : mine) {
    const bool later = newest.epoch > weights_epoch_ ||
                       (newest.epoch == weights_epoch_ && newest.weights.version > core_->version());
    if (!later) {
      ++stats_.weights_stale;
      return;  // the rest are older still
    }
    const uint64_t prev = core_->version();
    Status st = core_->ApplyWeights(newest.weights);
    if (!st.ok()) {
      ++stats_.weights_rejected;
      weights_rejects_.Add(Reject::kShape);
      if (RejectLogDue(weights_rejects_.Get(Reject::kShape)))
        spdlog::warn("{}: rejected weights v{} of model {}: {}", options_.agent_id, newest.weights.version,
                     newest.model_id, st.message());
      continue;
    }
    // Only weights that fit count as news of a learner epoch.
    OnEpoch(newest.epoch);
    if (newest.epoch == weights_epoch_ && newest.weights.version > prev + 1 && stats_.weights_applied > 0)
      stats_.versions_skipped += static_cast<long>(newest.weights.version - prev - 1);
    if (newest.epoch != weights_epoch_ && weights_epoch_ != 0)
      spdlog::info("{}: following learner {} (epoch {}) at v{}", options_.agent_id, newest.learner_id,
                   newest.epoch, newest.weights.version);
    weights_epoch_ = newest.epoch;
    ++stats_.weights_applied;
    stats_.version = core_->version();
    return;
  }
}

void AgentService::DrainAcks() {
  while (auto r = ports_.acks->TryTake()) {
    if (!r->ok() || r->value().disposed) continue;
    const AckMsg& a = r->value().value;
    if (a.agent_id != options_.agent_id) continue;
    // An episode this run never published (a broken or hostile peer's; other runs' acks stop at
    // the pump): not ours. It must not move the learner epoch (that resends everything) nor fill
    // the sync wait's table.
    if (static_cast<uint32_t>(a.episode_uid >> 32) != outbox_->run_id() ||
        ((a.episode_uid & 0xffffffffu) >= next_index_ && !outbox_->IsUnacked(a.episode_uid))) {
      ack_rejects_.Add(Reject::kUnknownId);
      if (RejectLogDue(ack_rejects_.Get(Reject::kUnknownId)))
        spdlog::warn("{}: ack for episode {:#x}, which this run never sent ({} so far)", options_.agent_id,
                     a.episode_uid, ack_rejects_.Get(Reject::kUnknownId));
      continue;
    }
    last_ack_ns_ = Clock::now().time_since_epoch().count();
    OnEpoch(a.learner_epoch);
    {
      // How long the learner takes to answer (first answer after the first send only): a learner
      // that is merely behind must not be taken for one that lost our acks.
      std::lock_guard<std::mutex> lock(mu_);
      if (auto it = sent_at_.find(a.episode_uid); it != sent_at_.end()) {
        const double ns = static_cast<double>((Clock::now() - it->second).count());
        ack_latency_ns_ = ack_latency_ns_ == 0 ? ns : 0.9 * ack_latency_ns_ + 0.1 * ns;
        sent_at_.erase(it);
      }
    }
    // Sync: a "pending" ack (durable, waiting for a label) does not end the episode; if the
    // learner restarts before the final ack reaches us, resending it is how we ask again (the
    // learner answers a done episode with its stored result).
    if (!a.pending || !options_.sync) {
      Status st = outbox_->MarkAcked(a.episode_uid);  // memory only: the outbox writes it
      if (!st.ok()) spdlog::warn("{}: outbox: {}", options_.agent_id, st.message());
    }
    ++stats_.acks;
    if (a.duplicate) ++stats_.duplicate_acks;
    if (a.model_id != options_.model_id && !a.model_id.empty()) {
      spdlog::info("{}: the learner serves this agent model '{}' (was '{}')", options_.agent_id, a.model_id,
                   options_.model_id);
      options_.model_id = a.model_id;
    }
    if (!a.pending) finals_[a.episode_uid] = Final{a.learner_epoch, a.weights_version};
  }
  // Only the sync wait reads finals_: keep it from growing in async mode.
  if (!options_.sync) finals_.clear();
}

namespace {
StatusCounters Concat(StatusCounters a, const StatusCounters& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
}  // namespace

StatusCounters AgentService::rejected_counters() const {
  StatusCounters c;
  ports_.weights->AppendRejected(&c);
  ports_.acks->AppendRejected(&c);
  if (ports_.memory_in != nullptr) ports_.memory_in->AppendRejected(&c);
  weights_rejects_.AppendTo(RejectPrefix("atena/weights"), &c);
  ack_rejects_.AppendTo(RejectPrefix("atena/ack"), &c);
  memory_rejects_.AppendTo(RejectPrefix("atena/house_memory"), &c);
  return c;
}

void AgentService::PublishStatus(const std::string& health, bool force) {
  if (!force && !heartbeat_.Due(Clock::now())) return;
  heartbeat_.Beat(Clock::now(), health, options_.sync ? "sync" : "async",
                  {options_.model_id, core_->version()},
                  Concat({{"episodes", static_cast<double>(stats_.episodes)},
                          {"weights_applied", static_cast<double>(stats_.weights_applied)},
                          {"weights_rejected", static_cast<double>(stats().weights_rejected)},
                          {"sync_timeouts", static_cast<double>(stats_.sync_timeouts)},
                          {"unacknowledged", static_cast<double>(outbox_->unacked())},
                          {"resent", static_cast<double>(stats_.resent)},
                          {"memory_published", static_cast<double>(stats_published_memory_.load())},
                          {"memory_peer_states", static_cast<double>(stats_.memory_peer_states)},
                          {"memory_refused", static_cast<double>(stats_.memory_refused)}},
                         rejected_counters()),
                  force);
}

Status AgentService::CheckUnique(const std::atomic<bool>& stop) {
  if (ports_.peers == nullptr || options_.unique_check_s <= 0) return Status::Ok();
  const auto deadline = Clock::now() + Seconds(options_.unique_check_s);
  while (!stop.load() && Clock::now() < deadline) {
    while (auto r = ports_.peers->TryTake()) {
      if (!r->ok() || r->value().disposed) continue;
      const StatusMsg& s = r->value().value;
      if (s.role != kRoleAgent || s.id != options_.agent_id || s.instance == heartbeat_.instance()) continue;
      if (s.health == "stopping") continue;
      const uint64_t now = UnixMs();
      if (s.unix_ms + 10000 < now) continue;  // an old beat of a process gone
      return Status::FailedPrecondition(
          "another agent with id '" + options_.agent_id + "' is running (heard " +
          std::to_string(now - std::min(now, s.unix_ms)) + " ms ago); give each agent its own --id");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return Status::Ok();
}

bool AgentService::AwaitUpdate(uint64_t uid, const std::atomic<bool>& stop) {
  auto deadline = Clock::now() + Seconds(options_.sync_timeout_s);
  Final f;
  for (;;) {
    DrainAcks();
    // Weights are read meanwhile too: a new learner epoch in them (a restart while this episode
    // was in flight) is what sends the episode again.
    DrainWeights();
    if (auto it = finals_.find(uid); it != finals_.end()) {
      f = it->second;
      finals_.erase(it);
      break;
    }
    if (stop.load() || Clock::now() >= deadline) return false;
    wake_.WaitUntil(std::min(deadline, Clock::now() + std::chrono::milliseconds(200)));
  }
  deadline = Clock::now() + Seconds(options_.sync_timeout_s);
  for (;;) {
    DrainWeights();
    if (HaveWeights(f.epoch, f.version)) return true;
    if (stop.load() || Clock::now() >= deadline) return false;
    wake_.WaitUntil(std::min(deadline, Clock::now() + std::chrono::milliseconds(200)));
  }
}

void AgentService::AwaitInitialWeights(double timeout_s, const std::atomic<bool>& stop) {
  const auto deadline = Clock::now() + Seconds(timeout_s);
  while (!stop.load() && Clock::now() < deadline && stats_.weights_applied == 0 &&
         stats_.weights_stale == 0) {
    DrainWeights();
    wake_.WaitUntil(std::min(deadline, Clock::now() + std::chrono::milliseconds(50)));
  }
}

namespace {
// The navigation thread's time between two navigations (see AgentStats): the gap after an episode
// is closed when the next navigation starts (or the loop ends); what explains part of it (a
// backlog pause, the sync wait) is subtracted to give the stall, and the scheduler's accounting
// splits the stall into waiting for a CPU and being blocked.
class StallClock {
 public:
  explicit StallClock(AgentStats* stats) : stats_(stats) {}
  void Open(Clock::time_point t) {
    from_ = t;
    sched_from_ = ThreadSched();
    explained_ms_ = 0;
  }
  void Explain(double ms) { explained_ms_ += ms; }
  void Close(Clock::time_point now) {
    if (!from_) return;
    const double gap = MsBetween(*from_, now);
    stats_->gap_ms.push_back(gap);
    stats_->stall_ms.push_back(std::max(0.0, gap - explained_ms_));
    stats_->max_stall_ms = std::max(stats_->max_stall_ms, stats_->stall_ms.back());
    if (auto sched = ThreadSched(); sched && sched_from_) {
      const double queued = sched->queued - sched_from_->queued;
      stats_->cpu_wait_ms.push_back(queued);
      stats_->blocked_ms.push_back(
          std::max(0.0, stats_->stall_ms.back() - (sched->run - sched_from_->run) - queued));
    }
    from_.reset();
  }

 private:
  AgentStats* stats_;
  std::optional<Clock::time_point> from_;
  std::optional<SchedMs> sched_from_;
  double explained_ms_ = 0;
};
}  // namespace

void AgentService::ResumeUnacked(const std::atomic<bool>& stop) {
  // A resumed run: what the previous process never had acknowledged goes out first; in sync mode
  // its updates are awaited, so the next episode runs with the weights it would have had.
  if (outbox_->unacked() > 0) {
    DrainWeights();
    if (epoch_seen_ == 0) {  // no learner epoch yet: send now, a learner's epoch resends again
      Enqueue(outbox_->Unacked());
    }
    if (options_.sync) {
      for (uint64_t uid : outbox_->Unacked())
        if (!AwaitUpdate(uid, stop) && !stop.load()) ++stats_.sync_timeouts;
    }
  }
  // Shared memory: what this agent remembers from before (a resumed run's state directory) goes
  // out at once, so peers that joined meanwhile have it.
  if (memory_ != nullptr && options_.memory == memory::MemoryMode::kShared && ports_.memory_out != nullptr)
    for (const auto& [scan, own] : memory_->own_all()) {
      HouseMemoryMsg m{scan, options_.agent_id, own.version(), memory::EncodeBuildingMemory(own)};
      if (ports_.memory_out->Write(m).ok()) {
        stats_published_memory_.fetch_add(1, std::memory_order_relaxed);
        published_memory_bytes_.fetch_add(static_cast<long>(m.state.size()), std::memory_order_relaxed);
      }
    }
}

double AgentService::PauseForBacklog(const std::atomic<bool>& stop) {
  if (static_cast<int>(outbox_->unacked()) < options_.max_backlog || stop.load()) return 0;
  const auto t_pause = Clock::now();
  ++stats_.outbox_full_waits;  // bounded outbox: pause, never drop
  while (static_cast<int>(outbox_->unacked()) >= options_.max_backlog && !stop.load()) {
    wake_.WaitUntil(Clock::now() + std::chrono::milliseconds(100));
    DrainAcks();
    DrainWeights();
  }
  stats_.backlog_ms.push_back(MsBetween(t_pause, Clock::now()));
  return stats_.backlog_ms.back();
}

Result<std::shared_ptr<const memory::EpisodeObservations>> AgentService::Remember(const Episode& ep,
                                                                                  const Trajectory& traj,
                                                                                  uint64_t uid) {
  if (memory_ == nullptr) return std::shared_ptr<const memory::EpisodeObservations>();
  ATENA_ASSIGN_OR_RETURN_WITH(auto obs, core_->Observe(traj, uid), "episode " + ep.instr_id);
  auto seen = std::make_shared<const memory::EpisodeObservations>(std::move(obs));
  const memory::BuildingMemory* changed = memory_->FeedOwn(*seen);
  if (changed != nullptr && options_.memory == memory::MemoryMode::kShared) {
    HouseMemoryMsg m{changed->scan(), options_.agent_id, changed->version(),
                     memory::EncodeBuildingMemory(*changed)};
    std::lock_guard<std::mutex> lock(mu_);
    // An unpublished older state of the building is contained in this one, which goes out once
    // its own (later) episode is durable: the older one need not go out at all.
    for (auto it = memory_pending_.begin(); it != memory_pending_.end();)
      it = it->second.scan == m.scan ? memory_pending_.erase(it) : std::next(it);
    memory_pending_[uid] = std::move(m);
  }
  return seen;
}

TrajectoryMsg AgentService::MakeTrajectoryMsg(const Episode& ep, int index, uint64_t uid,
                                              Trajectory&& traj) const {
  const NavGraph* g = graphs_->find(ep.scan);
  TrajectoryMsg msg;
  msg.agent_id = options_.agent_id;
  msg.model_id = options_.model_id;
  msg.episode_uid = uid;
  msg.episode_index = static_cast<uint64_t>(index);
  msg.dataset = options_.dataset;
  msg.instruction = ep.instruction;
  msg.path_ids.clear();
  for (int v : traj.path) msg.path_ids.push_back(g->id(v));
  msg.candidate_ids.resize(traj.steps.size());
  for (size_t s = 0; s < traj.steps.size(); ++s) {
    auto& ids = msg.candidate_ids[s];
    ids.clear();
    for (int v : traj.steps[s].cand_vp) ids.push_back(v < 0 ? std::string() : g->id(v));
  }
  msg.traj = std::move(traj);
  return msg;
}

bool AgentService::AwaitEpisodeUpdate(const Episode& ep, uint64_t uid, Clock::time_point t_end,
                                      Clock::time_point t_pub, const std::atomic<bool>& stop,
                                      double* waited_ms) {
  const uint64_t before = core_->version();
  if (!AwaitUpdate(uid, stop)) {
    if (stop.load()) return false;
    ++stats_.sync_timeouts;
    spdlog::warn("{}: no update for episode {} within {} s; going on with v{}", options_.agent_id,
                 ep.instr_id, options_.sync_timeout_s, core_->version());
  }
  const auto t_done = Clock::now();
  stats_.wait_ms.push_back(MsBetween(t_pub, t_done));
  *waited_ms = stats_.wait_ms.back();
  if (core_->version() != before)
    stats_.update_ms.push_back(MsBetween(t_end, t_done));  // episode end → applied
  return true;
}

void AgentService::DrainToLearner(const std::atomic<bool>& stop) {
  // Wait for the learner to acknowledge everything, for up to drain_timeout_s of time with a
  // learner matched (a partition does not use it up: the agent waits for a learner to come back,
  // until stopped). What is left stays in the outbox for a resumed run.
  Clock::duration drain_left = Seconds(options_.drain_timeout_s);
  bool waiting_reported = false;
  for (auto last = Clock::now();
       outbox_->unacked() > 0 && !stop.load() && drain_left > Clock::duration::zero();) {
    DrainAcks();
    DrainWeights();
    const bool reachable = ports_.trajectories->matched() > 0;
    PublishStatus(reachable ? "draining" : "waiting for a learner", false);
    if (!reachable && !waiting_reported)
      spdlog::warn(
          "{}: no learner reachable; holding {} unacknowledged trajectories until one is (Ctrl-C to stop: "
          "they stay in the outbox for --resume)",
          options_.agent_id, outbox_->unacked());
    waiting_reported = !reachable;
    wake_.WaitUntil(Clock::now() + std::chrono::milliseconds(100));
    const auto now = Clock::now();
    if (reachable) drain_left -= now - last;
    last = now;
  }
  DrainAcks();
  DrainWeights();
}

void AgentService::FinalStats() {
  stats_.backlog_left = static_cast<long>(outbox_->unacked());
  stats_.unacknowledged = stats_.backlog_left > 0;
  stats_.publish_retries = publish_retries_.load();
  stats_.resent += probed_.load();
  if (stats_.unacknowledged)
    spdlog::warn("{}: {} trajectories not acknowledged by a learner; they stay in {} for --resume",
                 options_.agent_id, stats_.backlog_left,
                 outbox_->dir().empty() ? "memory (lost: no state directory)" : outbox_->dir());
  stats_.version = core_->version();
  stats_.memory_published = stats_published_memory_.load();
}

Result<std::vector<Prediction>> AgentService::Run(const std::vector<const Episode*>& episodes,
                                                  const std::atomic<bool>& stop,
                                                  const std::function<void(int, int)>& progress) {
  ATENA_RETURN_IF_ERROR(ValidateAgentOptions(options_));
  ATENA_RETURN_IF_ERROR(CheckUnique(stop));
  const int n = static_cast<int>(episodes.size());
  PublishStatus("ok", true);
  stats_.initial_version = core_->version();
  const int first = static_cast<int>(outbox_->predictions().size());
  stats_.resumed_at = first;
  next_index_ = static_cast<uint64_t>(first);  // a resumed run published those before
  if (first > n)
    return Status::FailedPrecondition("the outbox holds " + std::to_string(first) +
                                      " finished episodes, the stream " + std::to_string(n));
  ResumeUnacked(stop);
  StallClock stall(&stats_);
  for (int i = first; i < n && !stop.load(); ++i) {
    const Episode& ep = *episodes[i];
    const auto t_drain = Clock::now();
    DrainAcks();
    DrainWeights();  // between episodes: the newest complete weights, or none
    stats_.weights_ms.push_back(MsBetween(t_drain, Clock::now()));
    stall.Explain(PauseForBacklog(stop));
    DrainMemory();
    const auto t0 = Clock::now();
    stall.Close(t0);
    ATENA_ASSIGN_OR_RETURN(auto traj,
                           core_->Navigate(ep, memory_ != nullptr ? memory_->View(ep.scan) : nullptr));
    const uint64_t uid = EpisodeUid(outbox_->run_id(), static_cast<uint64_t>(i));
    ATENA_ASSIGN_OR_RETURN(auto seen, Remember(ep, traj, uid));
    const auto t1 = Clock::now();
    stall.Open(t1);
    stats_.nav_ms.push_back(MsBetween(t0, t1));

    TrajectoryMsg msg = MakeTrajectoryMsg(ep, i, uid, std::move(traj));
    Prediction p;
    p.instr_id = ep.instr_id;
    p.trajectory = msg.path_ids;
    p.pred_obj_id = msg.traj.pred_obj_id;
    const auto t_pub = Clock::now();
    // A hand-off, no I/O: the outbox's writer makes it durable, then the sender publishes it.
    if (Status st = outbox_->Add(std::move(msg), p, std::move(seen)); !st.ok())
      return st.WithContext("recording episode " + ep.instr_id);
    stats_.handoff_ms.push_back(MsBetween(t_pub, Clock::now()));
    ++stats_.episodes;
    next_index_ = static_cast<uint64_t>(i) + 1;

    if (options_.sync) {
      double waited_ms = 0;
      if (!AwaitEpisodeUpdate(ep, uid, t1, t_pub, stop, &waited_ms)) break;
      stall.Explain(waited_ms);
    } else {
      stats_.wait_ms.push_back(0.0);
    }
    PublishStatus("ok", false);
    if (progress) progress(i + 1, n);
  }
  stall.Close(Clock::now());
  // What was navigated is made durable before the drain and before a stop returns (a clean stop
  // loses nothing; a kill loses only what was never published).
  if (Status st = outbox_->Flush(); !st.ok()) return st.WithContext("outbox");
  DrainToLearner(stop);
  FinalStats();
  PublishStatus("stopping", true);
  return outbox_->predictions();
}

}  // namespace atena
