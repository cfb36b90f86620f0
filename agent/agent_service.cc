#include "agent/agent_service.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <random>
#include <thread>

#include "common/service/retry.h"

namespace atena {

namespace {
using Clock = std::chrono::steady_clock;
double MsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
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
  if (o.max_backlog < 0) return Status::InvalidArgument("max backlog must be >= 0");
  if (!(o.drain_timeout_s >= 0)) return Status::InvalidArgument("drain timeout must be >= 0 seconds");
  return Status::Ok();
}

AgentService::AgentService(AgentCore* core, const GraphSet* graphs, const AgentPorts& ports,
                           const AgentOptions& options)
    : core_(core),
      graphs_(graphs),
      ports_(ports),
      options_(options),
      heartbeat_(options.agent_id, kRoleAgent, options.status_period_s, ports.status) {
  // Episode uids must not repeat across runs of the same agent id (a restarted agent must not be
  // mistaken for its predecessor): a random 32-bit run id above a 32-bit sequence number.
  uid_base_ = static_cast<uint64_t>(std::random_device{}()) << 32;
  ports_.weights->SetNotify([this] { wake_.Poke(); });
  ports_.acks->SetNotify([this] { wake_.Poke(); });
}

AgentService::~AgentService() {
  // The readers outlive the service: stop them from poking a destroyed Wakeup.
  ports_.weights->SetNotify({});
  ports_.acks->SetNotify({});
}

void AgentService::DrainWeights() {
  std::optional<WeightsMsg> newest;
  // Weights of another model are kept (newest per model): the ack that moves this agent to that
  // model (one model per agent) may be read after them.
  if (auto it = other_weights_.find(options_.model_id); it != other_weights_.end()) {
    newest = std::move(it->second);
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
      auto& kept = other_weights_[w.value.model_id];
      if (w.value.weights.version >= kept.weights.version) kept = std::move(w.value);
      continue;
    }
    if (!newest || w.value.weights.version > newest->weights.version) newest = std::move(w.value);
  }
  if (!newest) return;
  if (newest->weights.version <= core_->version()) {
    ++stats_.weights_stale;
    return;
  }
  if (newest->weights.version > core_->version() + 1 && stats_.weights_applied > 0)
    stats_.versions_skipped += static_cast<long>(newest->weights.version - core_->version() - 1);
  Status st = core_->ApplyWeights(newest->weights);
  if (!st.ok()) {
    ++stats_.weights_rejected;
    spdlog::warn("{}: rejected weights v{} of model {}: {}", options_.agent_id, newest->weights.version,
                 newest->model_id, st.message());
    return;
  }
  ++stats_.weights_applied;
  stats_.version = core_->version();
}

void AgentService::DrainAcks() {
  while (auto r = ports_.acks->TryTake()) {
    if (!r->ok() || r->value().disposed) continue;
    const AckMsg& a = r->value().value;
    if (a.agent_id != options_.agent_id) continue;
    ++stats_.acks;
    if (a.model_id != options_.model_id && !a.model_id.empty()) {
      spdlog::info("{}: the learner serves this agent model '{}' (was '{}')", options_.agent_id, a.model_id,
                   options_.model_id);
      options_.model_id = a.model_id;
    }
    acked_ = true;
    acked_uid_ = a.episode_uid;
    acked_version_ = a.weights_version;
  }
}

void AgentService::PublishStatus(const std::string& health, bool force) {
  heartbeat_.Beat(Clock::now(), health, options_.sync ? "sync" : "async",
                  {options_.model_id, core_->version()},
                  {{"episodes", static_cast<double>(stats_.episodes)},
                   {"weights_applied", static_cast<double>(stats_.weights_applied)},
                   {"weights_rejected", static_cast<double>(stats_.weights_rejected)},
                   {"sync_timeouts", static_cast<double>(stats_.sync_timeouts)}},
                  force);
}

Status AgentService::Publish(const TrajectoryMsg& m, const std::atomic<bool>& stop) {
  if (ports_.trajectories->matched() == 0) {
    backlog_.push_back(m);
    ++stats_.backlogged;
    if (static_cast<int>(backlog_.size()) > options_.max_backlog) {
      backlog_.pop_front();
      ++stats_.backlog_dropped;
      spdlog::warn("{}: no learner for {} episodes; dropping the oldest held trajectory", options_.agent_id,
                   backlog_.size());
    }
    return Status::Ok();
  }
  while (!backlog_.empty()) {
    ATENA_RETURN_IF_ERROR(Write(backlog_.front(), stop));
    backlog_.pop_front();
  }
  return Write(m, stop);
}

Status AgentService::Write(const TrajectoryMsg& m, const std::atomic<bool>& stop) {
  // KEEP_ALL: the writer's history is full because the learner is behind or gone. Keep the
  // sample (nothing lost) and retry; navigation is paused only while the buffer is full.
  RetryOptions ro;
  ro.timeout_s = options_.publish_timeout_s;
  ro.stop = &stop;
  ro.what = options_.agent_id + ": trajectory " + m.traj.instr_id;
  return WriteWithRetry(ports_.trajectories, m, ro, &stats_.publish_retries);
}

bool AgentService::AwaitUpdate(uint64_t uid, const std::atomic<bool>& stop) {
  auto deadline = Clock::now() + Seconds(options_.sync_timeout_s);
  for (;;) {
    DrainAcks();
    if (acked_ && acked_uid_ == uid) break;
    if (stop.load() || Clock::now() >= deadline) return false;
    wake_.WaitUntil(std::min(deadline, Clock::now() + std::chrono::milliseconds(200)));
  }
  deadline = Clock::now() + Seconds(options_.sync_timeout_s);
  for (;;) {
    DrainWeights();
    if (core_->version() >= acked_version_) return true;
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

Result<std::vector<Prediction>> AgentService::Run(const std::vector<const Episode*>& episodes,
                                                  const std::atomic<bool>& stop,
                                                  const std::function<void(int, int)>& progress) {
  ATENA_RETURN_IF_ERROR(ValidateAgentOptions(options_));
  std::vector<Prediction> preds;
  preds.reserve(episodes.size());
  const int n = static_cast<int>(episodes.size());
  PublishStatus("ok", true);
  stats_.initial_version = core_->version();
  for (int i = 0; i < n && !stop.load(); ++i) {
    const Episode& ep = *episodes[i];
    DrainAcks();
    DrainWeights();  // between episodes: the newest complete weights, or none
    const auto t0 = Clock::now();
    auto traj = core_->Navigate(ep);
    if (!traj.ok()) return traj.status();
    const auto t1 = Clock::now();
    stats_.nav_ms.push_back(MsBetween(t0, t1));

    const NavGraph* g = graphs_->find(ep.scan);
    msg_.agent_id = options_.agent_id;
    msg_.model_id = options_.model_id;
    msg_.episode_uid = uid_base_ | static_cast<uint64_t>(i);
    msg_.episode_index = static_cast<uint64_t>(i);
    msg_.dataset = options_.dataset;
    msg_.instruction = ep.instruction;
    msg_.path_ids.clear();
    for (int v : traj->path) msg_.path_ids.push_back(g->id(v));
    msg_.candidate_ids.resize(traj->steps.size());
    for (size_t s = 0; s < traj->steps.size(); ++s) {
      auto& ids = msg_.candidate_ids[s];
      ids.clear();
      for (int v : traj->steps[s].cand_vp) ids.push_back(v < 0 ? std::string() : g->id(v));
    }
    msg_.traj = std::move(traj).value();
    msg_.sent_ns = static_cast<uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
    const auto t_pub = Clock::now();
    Status st = Publish(msg_, stop);
    if (!st.ok()) return st.WithContext("publishing episode " + ep.instr_id);

    Prediction p;
    p.instr_id = ep.instr_id;
    p.trajectory = msg_.path_ids;
    p.pred_obj_id = msg_.traj.pred_obj_id;
    preds.push_back(std::move(p));
    ++stats_.episodes;

    if (options_.sync) {
      const uint64_t before = core_->version();
      if (!AwaitUpdate(msg_.episode_uid, stop)) {
        if (stop.load()) break;
        ++stats_.sync_timeouts;
        spdlog::warn("{}: no update for episode {} within {} s; going on with v{}", options_.agent_id,
                     ep.instr_id, options_.sync_timeout_s, core_->version());
      }
      const auto t_done = Clock::now();
      stats_.wait_ms.push_back(MsBetween(t_pub, t_done));
      if (core_->version() > before)
        stats_.update_ms.push_back(MsBetween(t1, t_done));  // episode end → applied
    } else {
      stats_.wait_ms.push_back(0.0);
    }
    PublishStatus("ok", false);
    if (progress) progress(i + 1, n);
  }
  const auto drain_deadline = Clock::now() + Seconds(options_.drain_timeout_s);
  while (!backlog_.empty() && ports_.trajectories->matched() == 0 && !stop.load() &&
         Clock::now() < drain_deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (!backlog_.empty() && ports_.trajectories->matched() > 0) {
    while (!backlog_.empty() && Write(backlog_.front(), stop).ok()) backlog_.pop_front();
  }
  stats_.backlog_left = static_cast<long>(backlog_.size());
  // Deleting the writer drops what the learner has not acknowledged yet (a busy learner's reader
  // history is full): wait for the acknowledgements while the learner is there.
  if (ports_.trajectories->matched() > 0) {
    Status fl = ports_.trajectories->Flush(0.5);
    while (!fl.ok() && ports_.trajectories->matched() > 0 && !stop.load() && Clock::now() < drain_deadline)
      fl = ports_.trajectories->Flush(0.5);
    if (!fl.ok()) {
      stats_.unacknowledged = true;
      spdlog::warn("{}: {}; the last trajectories may be lost", options_.agent_id, fl.message());
    }
  }
  if (!backlog_.empty())
    spdlog::warn("{}: {} trajectories never reached a learner", options_.agent_id, backlog_.size());
  DrainAcks();
  DrainWeights();
  stats_.version = core_->version();
  PublishStatus("stopping", true);
  return preds;
}

}  // namespace atena
