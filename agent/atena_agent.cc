// atena-agent: navigates a split's episodes with the pre-trained policy, publishes each finished
// episode's Trajectory over DDS and applies the learner's Weights between episodes.
//   --mode sync   waits for each episode's update (the paper's protocol; results equal atena-bench)
//   --mode async  never waits (deployment default: navigation does not depend on the learner)
// At the end: predictions (--predictions), the metrics when the split has ground truth, and a
// JSON summary (--summary) with the latency of every wait.
#include <CLI/CLI.hpp>
#include <iostream>
#include <thread>

#include "agent/agent_service.h"
#include "common/app/logging.h"
#include "common/app/percentiles.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/metrics/evaluator.h"
#include "common/nav/experiment.h"

namespace {
int Fail(const std::string& m) {
  std::cerr << "atena-agent: " << m << "\n";
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA agent: navigates episodes and streams trajectories to the learner over DDS"};
  std::string checkpoint, mode = "sync", predictions_out, summary_out;
  atena::AgentOptions ao;
  atena::app::DataFlags data;
  atena::app::DdsFlags ddsf;
  atena::app::LogFlags logf;
  uint64_t seed = 1;
  int max_episodes = 0, max_steps = atena::kMaxEpisodeSteps;
  double wait_learner_s = 30;
  app.add_option("--checkpoint", checkpoint, "Pre-trained policy (atena-pretrain)")->required();
  atena::app::AddDataFlags(app, &data);
  app.add_option("--seed", seed, "Experiment seed: the episode order (as atena-bench --seeds)")
      ->capture_default_str();
  app.add_option("--max-episodes", max_episodes, "Stream only the first N of the shuffled split (0 = all)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--max-steps", max_steps, "Step limit per episode")
      ->capture_default_str()
      ->check(CLI::Range(1, 200));
  app.add_option("--mode", mode, "sync | async")->capture_default_str();
  app.add_option("--id", ao.agent_id, "Agent id (unique per running agent)")->capture_default_str();
  app.add_option("--model", ao.model_id, "Weights instance to follow until the learner names one")
      ->capture_default_str();
  app.add_option("--sync-timeout", ao.sync_timeout_s, "Sync mode: seconds to wait for an update, then go on")
      ->capture_default_str();
  app.add_option(
         "--wait-learner", wait_learner_s,
         "Seconds to wait for a learner before the first episode (sync: required; async: then start anyway)")
      ->capture_default_str();
  app.add_option("--max-backlog", ao.max_backlog, "Trajectories held while no learner is matched")
      ->capture_default_str();
  app.add_option("--drain-timeout", ao.drain_timeout_s,
                 "After the last episode: seconds to wait for a learner to take held trajectories")
      ->capture_default_str();
  app.add_option("--predictions", predictions_out, "Write the predictions (atena-eval format)");
  app.add_option("--summary", summary_out, "Write metrics, counters and latencies as JSON");
  atena::app::AddDdsFlags(app, &ddsf);
  atena::app::AddLogFlags(app, &logf);
  CLI11_PARSE(app, argc, argv);

  auto st = atena::app::SetupLogging("agent", logf.level, logf.file);
  if (!st.ok()) return Fail(st.message());
  if (mode != "sync" && mode != "async") return Fail("--mode must be sync or async, not '" + mode + "'");
  ao.sync = mode == "sync";
  ao.dataset = data.task;
  st = atena::ValidateAgentOptions(ao);
  if (!st.ok()) return Fail(st.message());
  if (!(wait_learner_s >= 0)) return Fail("--wait-learner must be >= 0");

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.message());
  auto ds = atena::app::LoadData(data);
  if (!ds.ok()) return Fail(ds.message());
  const atena::EpisodeSet& split = *ds->split(data.split);
  atena::ObservationEncoder enc(ds->objects_or_null(), loaded->meta.visual_dim);
  if (auto fit = atena::app::CheckEncoderFits(enc, *loaded); !fit.ok()) return Fail(fit.message());
  atena::NavContext ctx{&enc, &loaded->tokenizer};
  std::vector<const atena::Episode*> episodes;
  for (int i : atena::EpisodeOrder(split.episodes.size(), atena::SeedsFor(seed).order, max_episodes))
    episodes.push_back(&split.episodes[i]);
  if (episodes.empty()) return Fail("split '" + data.split + "' has no episodes");

  auto nopt = atena::app::ResolveDds(ddsf, "atena-agent " + ao.agent_id);
  if (!nopt.ok()) return Fail(nopt.message());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.message());
  auto tw = atena::dds::DdsWriter<atena::TrajectoryMsg>::Create(node->get());
  auto wr = atena::dds::DdsReader<atena::WeightsMsg>::Create(node->get());
  auto ar = atena::dds::DdsReader<atena::AckMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s : {tw.status(), wr.status(), ar.status(), sw.status()})
    if (!s.ok()) return Fail(s.message());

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
      return Fail("no learner appeared within " + std::to_string(wait_learner_s) + " s (sync mode)");
    spdlog::warn("no learner yet; navigating anyway (async): trajectories wait in the writer's history");
  }

  atena::AgentCore core(*loaded->policy, ctx, &ds->graphs, max_steps);
  atena::AgentPorts ports{*tw, *wr, *ar, *sw};
  atena::AgentService agent(&core, &ds->graphs, ports, ao);
  if ((*tw)->matched() > 0) agent.AwaitInitialWeights(2.0, signals.flag());
  spdlog::info("{}: {} episodes of {} ({}), starting at weights v{}", ao.agent_id, episodes.size(),
               data.split, mode, core.version());
  const auto t0 = std::chrono::steady_clock::now();
  auto preds = agent.Run(episodes, signals.flag());
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!preds.ok()) return Fail(preds.message());
  const atena::AgentStats& s = agent.stats();

  nlohmann::json out;
  out["agent_id"] = ao.agent_id;
  out["mode"] = mode;
  out["episodes"] = s.episodes;
  out["stopped_early"] = s.episodes < static_cast<long>(episodes.size());
  out["final_version"] = s.version;
  out["weights_applied"] = s.weights_applied;
  out["weights_rejected"] = s.weights_rejected;
  out["weights_stale"] = s.weights_stale;
  out["versions_skipped"] = s.versions_skipped;
  out["acks"] = s.acks;
  out["sync_timeouts"] = s.sync_timeouts;
  out["publish_retries"] = s.publish_retries;
  out["backlogged"] = s.backlogged;
  out["backlog_dropped"] = s.backlog_dropped;
  out["backlog_left"] = s.backlog_left;
  out["initial_version"] = s.initial_version;
  out["unacknowledged"] = s.unacknowledged;
  out["wall_s"] = wall_s;
  out["nav_ms"] = atena::app::LatencyJson(s.nav_ms);
  out["wait_ms"] = atena::app::LatencyJson(s.wait_ms);
  out["update_ms"] = atena::app::LatencyJson(s.update_ms);
  if (!preds->empty()) {
    auto eval = atena::Evaluate(ds->graphs, split, *preds, ds->objects_or_null());
    if (!eval.ok()) return Fail(eval.message());
    out["metrics"] = atena::EvalResultToJson(*eval, false);
    const auto& m = eval->mean;
    std::printf("%s: %ld episodes  SR %.2f  SPL %.2f  NE %.2f  weights v%lu  updates applied %ld\n",
                ao.agent_id.c_str(), s.episodes, m.sr, m.spl, m.ne, static_cast<unsigned long>(s.version),
                s.weights_applied);
  }
  if (!predictions_out.empty()) {
    st = atena::WriteJsonFile(predictions_out, atena::PredictionsToJson(*preds), 2);
    if (!st.ok()) return Fail(st.message());
  }
  if (!summary_out.empty()) {
    st = atena::WriteJsonFile(summary_out, out, 2);
    if (!st.ok()) return Fail(st.message());
  }
  return 0;
}
