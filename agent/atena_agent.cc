// atena-agent: navigates a split's episodes with the pre-trained policy, publishes each finished
// episode's Trajectory over DDS and applies the learner's Weights between episodes.
//   --mode sync   waits for each episode's update (the paper's protocol; results equal atena-bench)
//   --mode async  never waits (deployment default: navigation does not depend on the learner)
// At the end: predictions (--predictions), the metrics when the split has ground truth, and a
// JSON summary (--summary) with the latency of every wait.
#include <CLI/CLI.hpp>
#include <iostream>
#include <thread>

#include "agent/agent_config.h"
#include "agent/agent_service.h"
#include "common/app/exit_codes.h"
#include "common/app/percentiles.h"
#include "common/app/process_flags.h"
#include "common/app/process_main.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/memory/memory_codec.h"
#include "common/metrics/evaluator.h"
#include "common/nav/experiment.h"

namespace {

using atena::config::FlagTable;
const FlagTable kAgentFlags = atena::config::Concat(
    {{{"--checkpoint", "agent.checkpoint", "Pre-trained policy (atena-pretrain); required"}},
     atena::config::DataFlagRows(),
     {{"--seed", "seed", "Experiment seed: the episode order (as atena-bench --seeds)"},
      {"--max-episodes", "agent.max_episodes", "Stream only the first N of the shuffled split (0 = all)"},
      {"--max-steps", "agent.max_steps", "Step limit per episode"},
      {"--mode", "agent.mode", "sync waits for each update (the paper's protocol); async never waits"},
      {"--id", "agent.id", "Agent id (unique per running agent)"},
      {"--model", "agent.model", "Weights instance to follow until the learner names one"},
      {"--sync-timeout", "agent.sync_timeout_s", "Sync mode: seconds to wait for an update, then go on"},
      {"--wait-learner", "agent.wait_learner_s",
       "Seconds to wait for a learner before the first episode (sync: required; async: then start anyway)"},
      {"--max-backlog", "agent.max_backlog",
       "Unacknowledged trajectories held before navigation pauses for the learner (nothing is dropped)"},
      {"--resume", "agent.resume", "Continue the interrupted run in the outbox directory (same episode ids)"},
      {"--fresh", "agent.fresh", "Discard an unfinished run in the outbox directory and start over"},
      {"--outbox-dir", "agent.outbox_dir",
       "Outbox and incremental predictions (empty: <state-dir>/agent-<id>)"},
      {"--drain-timeout", "agent.drain_timeout_s",
       "After the last episode: seconds (with a learner reachable) to wait for everything to be "
       "acknowledged"},
      {"--resend", "agent.resend_s",
       "Seconds without any ack before the oldest unacknowledged trajectories are sent again"},
      {"--predictions", "agent.predictions", "Write the predictions (atena-eval format)"},
      {"--memory", "agent.memory",
       "House memory: off, local (this agent's observations) or shared (and its peers', over DDS); the "
       "checkpoint must have been trained with it (atena-pretrain --memory)"},
      {"--memory-max-viewpoints", "agent.memory_bounds.max_viewpoints",
       "Memory bound: viewpoints per building"},
      {"--memory-ignore-writer", "agent.memory_ignore_writers",
       "Drop and ignore this peer writer's house memory (repeatable)"},
      {"--partition-index", "agent.partition_index",
       "This agent's part: of each building's episodes in stream order, the k-th with k mod count = index"},
      {"--partition-count", "agent.partition_count", "Agents the stream is split between (1 = no split)"},
      {"--first-instruction", "agent.first_instruction", "Stream only the first instruction of each path"},
      {"--summary", "agent.summary",
       "Write metrics, counters and latencies as JSON (empty: <state-dir>/atena-agent-<id>.summary.json)"}},
     atena::config::DdsFlagRows(),
     atena::config::LogFlagRows()});

namespace a = atena;

// What the configuration asks for, checked before anything is loaded (a bad value exits 2).
struct AgentPlan {
  a::AgentOptions ao;
  std::string mode, summary_out, outbox_dir;
  a::dds::NodeOptions node;
};

a::Result<AgentPlan> Plan(const a::app::ProcessMain& pm) {
  const a::proto::Deployment& cfg = pm.cfg();
  const a::proto::Agent& ac = cfg.agent();
  AgentPlan p;
  p.ao = a::ToAgentOptions(ac, cfg.data());
  ATENA_RETURN_IF_ERROR(a::ValidateAgentOptions(p.ao));
  ATENA_RETURN_IF_ERROR(a::config::ToDatasetSpec(cfg.data()).status());
  if (ac.partition_index() >= ac.partition_count())
    return a::Status::InvalidArgument("--partition-index " + std::to_string(ac.partition_index()) +
                                      " must be below --partition-count " +
                                      std::to_string(ac.partition_count()));
  ATENA_ASSIGN_OR_RETURN(p.node, pm.NodeOptionsFor(p.ao.agent_id));
  p.mode = p.ao.sync ? "sync" : "async";
  p.summary_out = a::config::PathOrDefault(ac.summary(), cfg.state_dir(),
                                           "atena-agent-" + p.ao.agent_id + ".summary.json");
  p.outbox_dir = a::config::PathOrDefault(ac.outbox_dir(), cfg.state_dir(), "agent-" + p.ao.agent_id);
  return p;
}

// What only a run needs (after --print-config).
a::Status CheckRunnable(const a::proto::Agent& ac) {
  if (ac.checkpoint().empty())
    return a::Status::InvalidArgument("no checkpoint: give --checkpoint or agent.checkpoint");
  if (ac.resume() && ac.fresh()) return a::Status::InvalidArgument("--resume and --fresh exclude each other");
  return a::Status::Ok();
}

// The episodes this agent streams: the split (or its first instruction per path) in the seed's
// order, this agent's part of each building's.
std::vector<const a::Episode*> StreamedEpisodes(const a::proto::Deployment& cfg,
                                                const a::EpisodeSet& streamed) {
  const a::proto::Agent& ac = cfg.agent();
  std::vector<const a::Episode*> episodes;
  for (int i : a::BuildingPartition(
           streamed,
           a::EpisodeOrder(streamed.episodes.size(), a::SeedsFor(cfg.seed()).order, ac.max_episodes()),
           ac.partition_index(), ac.partition_count()))
    episodes.push_back(&streamed.episodes[i]);
  return episodes;
}

a::Result<std::unique_ptr<a::AgentOutbox>> OpenOutbox(const AgentPlan& p, const a::proto::Deployment& cfg,
                                                      const std::vector<const a::Episode*>& episodes) {
  const a::proto::Agent& ac = cfg.agent();
  std::vector<std::string> stream_ids;
  for (const auto* e : episodes) stream_ids.push_back(e->instr_id);
  const bool memory_on = p.ao.memory != a::memory::MemoryMode::kOff;
  ATENA_ASSIGN_OR_RETURN(
      auto outbox, a::AgentOutbox::Open(
                       p.outbox_dir, p.ao.agent_id,
                       a::StreamFingerprint(stream_ids, a::TaskName(p.ao.dataset), cfg.data().split()),
                       static_cast<long>(episodes.size()),
                       ac.resume() ? a::OutboxStart::kResume
                                   : (ac.fresh() ? a::OutboxStart::kFresh : a::OutboxStart::kRefuseExisting),
                       memory_on ? &p.ao.memory_bounds : nullptr));
  if (outbox->resumed())
    spdlog::info("{}: resuming run {:08x} at episode {} of {} ({} unacknowledged)", p.ao.agent_id,
                 outbox->run_id(), outbox->predictions().size(), episodes.size(), outbox->unacked());
  return outbox;
}

// The agent's DDS endpoints (the house memory's only when it is shared).
struct AgentDds {
  std::unique_ptr<a::dds::Node> node;
  a::dds::DdsWriter<a::TrajectoryMsg>* trajectories = nullptr;
  a::dds::DdsReader<a::AckMsg>* acks = nullptr;
  a::AgentPorts ports;
};

a::Result<AgentDds> OpenEndpoints(const AgentPlan& p) {
  AgentDds d;
  ATENA_ASSIGN_OR_RETURN(d.node, a::dds::Node::Create(p.node));
  a::dds::Node* n = d.node.get();
  ATENA_ASSIGN_OR_RETURN(d.trajectories, a::dds::DdsWriter<a::TrajectoryMsg>::Create(n));
  d.ports.trajectories = d.trajectories;
  ATENA_ASSIGN_OR_RETURN(d.ports.weights, a::dds::DdsReader<a::WeightsMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.acks, a::dds::DdsReader<a::AckMsg>::Create(n));
  d.ports.acks = d.acks;
  ATENA_ASSIGN_OR_RETURN(d.ports.status, a::dds::DdsWriter<a::StatusMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.ports.peers, a::dds::DdsReader<a::StatusMsg>::Create(n));
  if (p.ao.memory == a::memory::MemoryMode::kShared) {
    ATENA_ASSIGN_OR_RETURN(d.ports.memory_out, a::dds::DdsWriter<a::HouseMemoryMsg>::Create(n));
    ATENA_ASSIGN_OR_RETURN(d.ports.memory_in, a::dds::DdsReader<a::HouseMemoryMsg>::Create(n));
  }
  return d;
}

// A learner is there when it reads our trajectories and its acks reach us. Sync mode cannot go on
// without one; async navigates anyway (trajectories wait in the outbox).
a::Status WaitForLearner(const AgentPlan& p, double wait_s, const AgentDds& d,
                         const std::atomic<bool>& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto waited = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  while ((d.trajectories->matched() == 0 || d.acks->matched() == 0) && waited() < wait_s && !stop.load())
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (d.trajectories->matched() > 0) return a::Status::Ok();
  if (p.ao.sync)
    return a::Status::Unavailable("no learner appeared within " + std::to_string(wait_s) + " s (sync mode)");
  spdlog::warn("no learner yet; navigating anyway (async): trajectories wait in the outbox");
  return a::Status::Ok();
}

nlohmann::json MemoryJson(const a::memory::MemoryStore& mem, const a::AgentStats& s,
                          a::memory::MemoryMode mode) {
  nlohmann::json buildings = nlohmann::json::object();
  for (const auto& [scan, own] : mem.own_all())
    buildings[scan] = {{"version", own.version()},
                       {"visited", own.visited().size()},
                       {"frontier", own.frontier().size()},
                       {"bytes", a::memory::EncodeBuildingMemory(own).size()}};
  return {{"mode", a::memory::MemoryModeName(mode)},
          {"own", buildings},
          {"published", s.memory_published},
          {"published_bytes", s.memory_published_bytes},
          {"peer_states", s.memory_peer_states},
          {"refused", s.memory_refused},
          {"ignored", s.memory_ignored},
          {"restored_viewpoints", s.memory_restored_viewpoints},
          {"peer_writers", mem.peer_writers()}};
}

// The navigation thread between two navigations (see AgentStats): stall_ms is what bounds "never
// blocked > 100 ms"; a pause for a full outbox is reported on its own.
nlohmann::json NavThreadJson(const a::AgentStats& s) {
  return {{"gap", a::app::LatencyJson(s.gap_ms)},
          {"stall", a::app::LatencyJson(s.stall_ms)},
          {"handoff", a::app::LatencyJson(s.handoff_ms)},
          {"weights", a::app::LatencyJson(s.weights_ms)},
          {"backlog_pause", a::app::LatencyJson(s.backlog_ms)},
          {"stall_cpu_wait", a::app::LatencyJson(s.cpu_wait_ms)},
          {"stall_blocked", a::app::LatencyJson(s.blocked_ms)}};
}

struct RunEnd {
  size_t episodes_total = 0, episodes_done = 0;
  uint32_t run_id = 0;
  bool stopped_by_signal = false;
  double wall_s = 0;
};

nlohmann::json SummaryJson(const AgentPlan& p, const a::AgentService& agent, const RunEnd& e) {
  const a::AgentStats& s = agent.stats();
  nlohmann::json out;
  out["agent_id"] = p.ao.agent_id;
  out["mode"] = p.mode;
  out["episodes"] = s.episodes;
  out["stopped_early"] = e.episodes_done < e.episodes_total;
  out["episodes_done"] = e.episodes_done;
  out["final_version"] = s.version;
  out["weights_applied"] = s.weights_applied;
  out["weights_rejected"] = s.weights_rejected;
  out["weights_stale"] = s.weights_stale;
  out["rejected_by_reason"] = nlohmann::json::object();
  for (const auto& [name, n] : agent.rejected_counters()) out["rejected_by_reason"][name] = n;
  out["versions_skipped"] = s.versions_skipped;
  out["acks"] = s.acks;
  out["sync_timeouts"] = s.sync_timeouts;
  out["publish_retries"] = s.publish_retries;
  out["resent"] = s.resent;
  out["duplicate_acks"] = s.duplicate_acks;
  out["outbox_full_waits"] = s.outbox_full_waits;
  out["backlog_left"] = s.backlog_left;
  out["resumed_at"] = s.resumed_at;
  out["run_id"] = e.run_id;
  out["max_stall_ms"] = s.max_stall_ms;
  out["stopped_by_signal"] = e.stopped_by_signal;
  out["initial_version"] = s.initial_version;
  out["unacknowledged"] = s.unacknowledged;
  out["wall_s"] = e.wall_s;
  if (const a::memory::MemoryStore* mem = agent.memory(); mem != nullptr)
    out["memory"] = MemoryJson(*mem, s, p.ao.memory);
  out["nav_ms"] = a::app::LatencyJson(s.nav_ms);
  out["wait_ms"] = a::app::LatencyJson(s.wait_ms);
  out["update_ms"] = a::app::LatencyJson(s.update_ms);
  out["nav_thread_ms"] = NavThreadJson(s);
  return out;
}

// The metrics (when the split has ground truth) into the summary and one line on stdout.
a::Status ReportMetrics(const a::Dataset& ds, const a::EpisodeSet& split,
                        const std::vector<a::Prediction>& preds, const AgentPlan& p, const a::AgentStats& s,
                        nlohmann::json* out) {
  if (preds.empty()) return a::Status::Ok();
  ATENA_ASSIGN_OR_RETURN(auto eval, a::Evaluate(ds.graphs, split, preds, ds.objects_or_null()));
  (*out)["metrics"] = a::EvalResultToJson(eval, false);
  const auto& m = eval.mean;
  std::printf("%s: %ld episodes  SR %.2f  SPL %.2f  NE %.2f  weights v%lu  updates applied %ld\n",
              p.ao.agent_id.c_str(), s.episodes, m.sr, m.spl, m.ne, static_cast<unsigned long>(s.version),
              s.weights_applied);
  return a::Status::Ok();
}

// Writes the predictions and the summary; a run whose every episode is acknowledged is marked
// finished (a later start begins a new run), else it says how to deliver the rest.
a::Status Finish(const AgentPlan& p, const a::proto::Agent& ac, const std::vector<a::Prediction>& preds,
                 size_t total, const a::AgentStats& s, const nlohmann::json& out, a::AgentOutbox* outbox) {
  if (!ac.predictions().empty())
    ATENA_RETURN_IF_ERROR(a::WriteJsonFile(ac.predictions(), a::PredictionsToJson(preds), 2));
  ATENA_RETURN_IF_ERROR(a::WriteJsonFile(p.summary_out, out, 2));
  if (!s.unacknowledged && preds.size() == total) ATENA_RETURN_IF_ERROR(outbox->MarkFinished());
  if (s.unacknowledged)
    return a::Status::Unavailable(std::to_string(s.backlog_left) +
                                  " trajectories were not acknowledged by a learner; they are kept in " +
                                  p.outbox_dir + ": run again with --resume to deliver them");
  return a::Status::Ok();
}

a::Status Run(a::app::ProcessMain& pm, const AgentPlan& p) {
  const a::proto::Deployment& cfg = pm.cfg();
  const a::proto::Agent& ac = cfg.agent();
  ATENA_RETURN_IF_ERROR(pm.StartLogging("agent"));
  ATENA_ASSIGN_OR_RETURN(auto loaded, a::LoadCheckpoint(ac.checkpoint()));
  ATENA_ASSIGN_OR_RETURN(auto ds, a::config::LoadData(cfg.data()));
  const std::string& split_name = cfg.data().split();
  const a::EpisodeSet& split = *ds.split(split_name);
  const bool memory_on = p.ao.memory != a::memory::MemoryMode::kOff;
  ATENA_ASSIGN_OR_RETURN(auto enc, a::app::MakeEncoder(ds, loaded, ac.checkpoint(), memory_on));
  a::NavContext ctx{enc.get(), &loaded.tokenizer};
  const a::EpisodeSet streamed = ac.first_instruction() ? a::FirstInstructionPerPath(split) : split;
  const std::vector<const a::Episode*> episodes = StreamedEpisodes(cfg, streamed);
  if (episodes.empty()) return a::Status::NotFound("split '" + split_name + "' has no episodes");
  ATENA_ASSIGN_OR_RETURN(auto outbox, OpenOutbox(p, cfg, episodes));
  ATENA_ASSIGN_OR_RETURN(AgentDds dds, OpenEndpoints(p));
  ATENA_RETURN_IF_ERROR(WaitForLearner(p, ac.wait_learner_s(), dds, pm.stop()));

  a::AgentCore core(*loaded.policy, ctx, &ds.graphs, ac.max_steps());
  a::AgentService agent(&core, &ds.graphs, dds.ports, p.ao, outbox.get());
  if (dds.trajectories->matched() > 0) agent.AwaitInitialWeights(2.0, pm.stop());
  spdlog::info("{}: {} episodes of {} ({}), starting at weights v{}", p.ao.agent_id, episodes.size(),
               split_name, p.mode, core.version());
  const auto t0 = std::chrono::steady_clock::now();
  // A summary of the run so far, replaced atomically now and then: a kill loses nothing that a
  // person reading it would miss (the predictions themselves are in the outbox directory).
  auto progress_summary = [&](int done, int total) {
    if (done % 25 != 0) return;
    const a::AgentStats& s = agent.stats();
    nlohmann::json partial{{"agent_id", p.ao.agent_id}, {"mode", p.mode},
                           {"episodes_done", done},     {"episodes_total", total},
                           {"version", s.version},      {"resent", s.resent},
                           {"in_progress", true},       {"unacknowledged", outbox->unacked()}};
    (void)a::WriteFileAtomically(p.summary_out, partial.dump(2) + "\n", false);
  };
  auto preds = agent.Run(episodes, pm.stop(), progress_summary);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!preds.ok()) return preds.status();
  nlohmann::json out =
      SummaryJson(p, agent, {episodes.size(), preds->size(), outbox->run_id(), pm.stop().load(), wall_s});
  ATENA_RETURN_IF_ERROR(ReportMetrics(ds, split, *preds, p, agent.stats(), &out));
  return Finish(p, ac, *preds, episodes.size(), agent.stats(), out, outbox.get());
}

}  // namespace

int main(int argc, char** argv) {
  atena::app::ProcessMain pm(
      "atena-agent", "ATENA agent: navigates episodes and streams trajectories to the learner over DDS");
  if (auto code = pm.Parse(kAgentFlags, argc, argv)) return *code;
  auto plan = Plan(pm);
  if (!plan.ok()) return pm.Exit(plan.status());
  if (pm.print_config()) return pm.PrintConfig({"data", "dds", "log", "agent"});
  if (atena::Status st = CheckRunnable(pm.cfg().agent()); !st.ok()) return pm.Exit(st);
  return pm.Exit(Run(pm, *plan));
}
