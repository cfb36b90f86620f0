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
#include "common/app/heap.h"
#include "common/app/logging.h"
#include "common/app/percentiles.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/memory/memory_codec.h"
#include "common/metrics/evaluator.h"
#include "common/nav/experiment.h"

namespace {

int Fail(const atena::Status& s) { return atena::app::Fail("atena-agent", s); }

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

}  // namespace

int main(int argc, char** argv) {
  atena::app::BoundHeapGrowth();
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA agent: navigates episodes and streams trajectories to the learner over DDS"};
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, kAgentFlags); !st.ok()) return Fail(st);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  const atena::proto::Agent& ac = cfg->agent();
  const atena::AgentOptions ao = atena::ToAgentOptions(ac, cfg->data());
  if (auto st = atena::ValidateAgentOptions(ao); !st.ok()) return Fail(st);
  if (auto spec = atena::config::ToDatasetSpec(cfg->data()); !spec.ok()) return Fail(spec.status());
  if (flags.print_config())
    return atena::app::PrintConfig("atena-agent", *cfg, {"data", "dds", "log", "agent"});
  const std::string& checkpoint = ac.checkpoint();
  if (checkpoint.empty())
    return Fail(atena::Status::InvalidArgument("no checkpoint: give --checkpoint or agent.checkpoint"));
  if (auto st = atena::config::CreateStateDir(cfg->state_dir()); !st.ok()) return Fail(st);
  const std::string& split_name = cfg->data().split();
  const std::string mode = ao.sync ? "sync" : "async";
  const double wait_learner_s = ac.wait_learner_s();
  const std::string summary_out = atena::config::PathOrDefault(
      ac.summary(), cfg->state_dir(), "atena-agent-" + ao.agent_id + ".summary.json");
  const std::string& predictions_out = ac.predictions();
  if (ac.resume() && ac.fresh())
    return Fail(atena::Status::InvalidArgument("--resume and --fresh exclude each other"));
  const std::string outbox_dir =
      atena::config::PathOrDefault(ac.outbox_dir(), cfg->state_dir(), "agent-" + ao.agent_id);

  auto st = atena::app::SetupLogging("agent", cfg->log());
  if (!st.ok()) return Fail(st);

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.status());
  auto ds = atena::config::LoadData(cfg->data());
  if (!ds.ok()) return Fail(ds.status());
  const atena::EpisodeSet& split = *ds->split(split_name);
  const bool memory_on = ao.memory != atena::memory::MemoryMode::kOff;
  auto enc = atena::app::MakeEncoder(*ds, *loaded, checkpoint, memory_on);
  if (!enc.ok()) return Fail(enc.status());
  atena::NavContext ctx{enc->get(), &loaded->tokenizer};
  if (ac.partition_index() >= ac.partition_count())
    return Fail(atena::Status::InvalidArgument("--partition-index " + std::to_string(ac.partition_index()) +
                                               " must be below --partition-count " +
                                               std::to_string(ac.partition_count())));
  const atena::EpisodeSet first_only = ac.first_instruction() ? atena::FirstInstructionPerPath(split) : split;
  const atena::EpisodeSet& streamed = first_only;
  std::vector<const atena::Episode*> episodes;
  for (int i :
       atena::BuildingPartition(streamed,
                                atena::EpisodeOrder(streamed.episodes.size(),
                                                    atena::SeedsFor(cfg->seed()).order, ac.max_episodes()),
                                ac.partition_index(), ac.partition_count()))
    episodes.push_back(&streamed.episodes[i]);
  if (episodes.empty()) return Fail(atena::Status::NotFound("split '" + split_name + "' has no episodes"));
  std::vector<std::string> stream_ids;
  for (const auto* e : episodes) stream_ids.push_back(e->instr_id);
  auto outbox = atena::AgentOutbox::Open(
      outbox_dir, ao.agent_id, atena::StreamFingerprint(stream_ids, atena::TaskName(ao.dataset), split_name),
      static_cast<long>(episodes.size()),
      ac.resume() ? atena::OutboxStart::kResume
                  : (ac.fresh() ? atena::OutboxStart::kFresh : atena::OutboxStart::kRefuseExisting),
      memory_on ? &ao.memory_bounds : nullptr);
  if (!outbox.ok()) return Fail(outbox.status());
  if ((*outbox)->resumed())
    spdlog::info("{}: resuming run {:08x} at episode {} of {} ({} unacknowledged)", ao.agent_id,
                 (*outbox)->run_id(), (*outbox)->predictions().size(), episodes.size(), (*outbox)->unacked());

  auto nopt = atena::app::ToNodeOptions(cfg->dds(), "atena-agent " + ao.agent_id);
  if (!nopt.ok()) return Fail(nopt.status());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.status());
  auto tw = atena::dds::DdsWriter<atena::TrajectoryMsg>::Create(node->get());
  auto wr = atena::dds::DdsReader<atena::WeightsMsg>::Create(node->get());
  auto ar = atena::dds::DdsReader<atena::AckMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  auto pr = atena::dds::DdsReader<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s : {tw.status(), wr.status(), ar.status(), sw.status(), pr.status()})
    if (!s.ok()) return Fail(s);
  // The shared house memory's topic: only agents that share one create its endpoints.
  atena::Writer<atena::HouseMemoryMsg>* memory_out = nullptr;
  atena::Reader<atena::HouseMemoryMsg>* memory_in = nullptr;
  if (ao.memory == atena::memory::MemoryMode::kShared) {
    auto mw = atena::dds::DdsWriter<atena::HouseMemoryMsg>::Create(node->get());
    auto mr = atena::dds::DdsReader<atena::HouseMemoryMsg>::Create(node->get());
    for (const atena::Status& s : {mw.status(), mr.status()})
      if (!s.ok()) return Fail(s);
    memory_out = *mw;
    memory_in = *mr;
  }

  // A learner is there when it reads our trajectories and its acks reach us.
  const auto t_wait = std::chrono::steady_clock::now();
  const auto waited = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_wait).count();
  };
  while (((*tw)->matched() == 0 || (*ar)->matched() == 0) && waited() < wait_learner_s &&
         !signals.flag().load())
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if ((*tw)->matched() == 0) {
    if (ao.sync)
      return Fail(atena::Status::Unavailable("no learner appeared within " + std::to_string(wait_learner_s) +
                                             " s (sync mode)"));
    spdlog::warn("no learner yet; navigating anyway (async): trajectories wait in the outbox");
  }

  atena::AgentCore core(*loaded->policy, ctx, &ds->graphs, ac.max_steps());
  atena::AgentPorts ports{*tw, *wr, *ar, *sw, *pr, memory_out, memory_in};
  atena::AgentService agent(&core, &ds->graphs, ports, ao, outbox->get());
  if ((*tw)->matched() > 0) agent.AwaitInitialWeights(2.0, signals.flag());
  spdlog::info("{}: {} episodes of {} ({}), starting at weights v{}", ao.agent_id, episodes.size(),
               split_name, mode, core.version());
  const auto t0 = std::chrono::steady_clock::now();
  // A summary of the run so far, replaced atomically now and then: a kill loses nothing that a
  // person reading it would miss (the predictions themselves are in the outbox directory).
  auto progress_summary = [&](int done, int total) {
    if (done % 25 != 0) return;
    const atena::AgentStats& s = agent.stats();
    nlohmann::json partial{{"agent_id", ao.agent_id}, {"mode", mode},
                           {"episodes_done", done},   {"episodes_total", total},
                           {"version", s.version},    {"resent", s.resent},
                           {"in_progress", true},     {"unacknowledged", (*outbox)->unacked()}};
    (void)atena::WriteFileAtomically(summary_out, partial.dump(2) + "\n", false);
  };
  auto preds = agent.Run(episodes, signals.flag(), progress_summary);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!preds.ok()) return Fail(preds.status());
  const atena::AgentStats& s = agent.stats();

  nlohmann::json out;
  out["agent_id"] = ao.agent_id;
  out["mode"] = mode;
  out["episodes"] = s.episodes;
  out["stopped_early"] = static_cast<long>(preds->size()) < static_cast<long>(episodes.size());
  out["episodes_done"] = preds->size();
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
  out["run_id"] = (*outbox)->run_id();
  out["max_stall_ms"] = s.max_stall_ms;
  out["stopped_by_signal"] = signals.flag().load();
  out["initial_version"] = s.initial_version;
  out["unacknowledged"] = s.unacknowledged;
  out["wall_s"] = wall_s;
  if (const atena::memory::MemoryStore* mem = agent.memory(); mem != nullptr) {
    nlohmann::json buildings = nlohmann::json::object();
    for (const auto& [scan, own] : mem->own_all())
      buildings[scan] = {{"version", own.version()},
                         {"visited", own.visited().size()},
                         {"frontier", own.frontier().size()},
                         {"bytes", atena::memory::EncodeBuildingMemory(own).size()}};
    out["memory"] = {{"mode", atena::memory::MemoryModeName(ao.memory)},
                     {"own", buildings},
                     {"published", s.memory_published},
                     {"published_bytes", s.memory_published_bytes},
                     {"peer_states", s.memory_peer_states},
                     {"refused", s.memory_refused},
                     {"ignored", s.memory_ignored},
                     {"restored_viewpoints", s.memory_restored_viewpoints},
                     {"peer_writers", mem->peer_writers()}};
  }
  out["nav_ms"] = atena::app::LatencyJson(s.nav_ms);
  out["wait_ms"] = atena::app::LatencyJson(s.wait_ms);
  out["update_ms"] = atena::app::LatencyJson(s.update_ms);
  // The navigation thread between two navigations (see AgentStats): stall_ms is what the issue's
  // "never blocked > 100 ms" bounds; a pause for a full outbox is reported on its own.
  out["nav_thread_ms"] = {{"gap", atena::app::LatencyJson(s.gap_ms)},
                          {"stall", atena::app::LatencyJson(s.stall_ms)},
                          {"handoff", atena::app::LatencyJson(s.handoff_ms)},
                          {"weights", atena::app::LatencyJson(s.weights_ms)},
                          {"backlog_pause", atena::app::LatencyJson(s.backlog_ms)},
                          {"stall_cpu_wait", atena::app::LatencyJson(s.cpu_wait_ms)},
                          {"stall_blocked", atena::app::LatencyJson(s.blocked_ms)}};
  if (!preds->empty()) {
    auto eval = atena::Evaluate(ds->graphs, split, *preds, ds->objects_or_null());
    if (!eval.ok()) return Fail(eval.status());
    out["metrics"] = atena::EvalResultToJson(*eval, false);
    const auto& m = eval->mean;
    std::printf("%s: %ld episodes  SR %.2f  SPL %.2f  NE %.2f  weights v%lu  updates applied %ld\n",
                ao.agent_id.c_str(), s.episodes, m.sr, m.spl, m.ne, static_cast<unsigned long>(s.version),
                s.weights_applied);
  }
  if (!predictions_out.empty()) {
    st = atena::WriteJsonFile(predictions_out, atena::PredictionsToJson(*preds), 2);
    if (!st.ok()) return Fail(st);
  }
  st = atena::WriteJsonFile(summary_out, out, 2);
  if (!st.ok()) return Fail(st);
  if (!s.unacknowledged && preds->size() == episodes.size()) {
    st = (*outbox)->MarkFinished();
    if (!st.ok()) return Fail(st);
  }
  if (s.unacknowledged)
    return Fail(
        atena::Status::Unavailable(std::to_string(s.backlog_left) +
                                   " trajectories were not acknowledged by a learner; they are kept in " +
                                   outbox_dir + ": run again with --resume to deliver them"));
  return atena::app::kExitOk;
}
