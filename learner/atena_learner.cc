// atena-learner: owns the adaptation engine. Receives trajectories over DDS, routes each episode
// (self-prediction head, or a person through a LabelRequest), applies the method's update and
// publishes the new Weights; runs until SIGINT/SIGTERM. Method and hyperparameters as atena-bench.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/app/process_main.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/core/hash.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "common/nav/oracle.h"
#include "learner/learner_config.h"
#include "learner/learner_service.h"
#include "learner/learner_state.h"

namespace {

using atena::config::FlagTable;
const FlagTable kLearnerFlags = atena::config::Concat(
    {{{"--checkpoint", "learner.checkpoint", "Pre-trained policy (the agents' checkpoint); required"},
      {"--method", "learner.adaptation.method", "Adaptation method"}},
     atena::config::AdaptFlagRows(),
     {{"--sampling", "learner.sampling.kind", "Which episodes go to a person"},
      {"--fraction", "learner.sampling.fraction", "random/consecutive share of episodes"},
      {"--expected-episodes", "learner.sampling.expected_episodes", "consecutive: length of the stream"},
      {"--seed", "seed", "Experiment seed (as atena-bench --seeds): seeds the feedback sampler"},
      {"--id", "learner.id", "Learner id"},
      {"--model-per-agent", "learner.model_per_agent", "One model per agent instead of one shared model"},
      {"--label-timeout", "learner.label_timeout_s", "Seconds a human-routed episode waits for its label"},
      {"--on-timeout", "learner.on_timeout", "What a timed-out episode does"},
      {"--summary", "learner.summary",
       "Write the counters and throughput as JSON on exit (empty: "
       "<state-dir>/atena-learner-<id>.summary.json)"},
      {"--exit-after", "learner.exit_after",
       "Exit once this many trajectories are finished (0 = run until SIGINT/SIGTERM)"},
      {"--state", "learner.state_file",
       "Shared model: resume from this file when it exists (and the journal is empty), save the adapted "
       "policy there on exit"},
      {"--durable", "learner.durable",
       "Write-ahead log + snapshots: a killed learner continues where it was"},
      {"--journal-dir", "learner.journal_dir", "Journal directory (empty: <state-dir>/learner-<id>)"},
      {"--snapshot-every", "learner.snapshot_every",
       "Snapshot (and compact the log) after this many records"},
      {"--fresh", "learner.fresh",
       "Start from the checkpoint; an existing journal is moved to <journal-dir>.previous"},
      {"--gold-rate", "learner.gold_rate",
       "Share of episodes scored against the truth (gold checks; needs the data flags)"},
      {"--labeler-filter", "learner.labeler_filter", "Labels of a labeler below the gold-accuracy threshold"},
      {"--labeler-min-gold-accuracy", "learner.labeler_min_gold_accuracy",
       "Gold accuracy below which a labeler is filtered"},
      {"--labeler-min-gold-checks", "learner.labeler_min_gold_checks",
       "Gold checks before a labeler is judged"},
      {"--labeler-gold-hysteresis", "learner.labeler_gold_hysteresis",
       "A filtered labeler is let back at the threshold plus this"}},
     atena::config::DataFlagRows(),
     atena::config::DdsFlagRows(),
     atena::config::LogFlagRows()});

namespace a = atena;

// Gold checks know the answer only with the dataset (the same success rule as atena-eval's); it
// stays where the truth function points to it.
struct GoldData {
  a::Dataset ds;
  std::optional<a::ScriptedOracle> oracle;
};

a::Status SetUpGold(const a::proto::Deployment& cfg, a::LearnerOptions* lo, std::unique_ptr<GoldData>* gold) {
  if (cfg.data().world().empty() && cfg.data().connectivity().empty())
    return a::Status::InvalidArgument(
        "--gold-rate > 0 needs the dataset: give --world DIR, or --connectivity with --train/--val (and "
        "--bbox for REVERIE)");
  *gold = std::make_unique<GoldData>();
  ATENA_ASSIGN_OR_RETURN_WITH((*gold)->ds, a::config::LoadData(cfg.data()), "--gold-rate");
  GoldData* g = gold->get();
  g->oracle.emplace(&g->ds.graphs, g->ds.split(cfg.data().split()), g->ds.objects_or_null(),
                    a::OracleConfig{});
  // Over DDS the path arrives as viewpoint ids (the indices are the agent's): only what the
  // success rule reads — the episode and the final viewpoint — is rebuilt.
  lo->gold_truth = [o = &*g->oracle, graphs = &g->ds.graphs](const a::TrajectoryMsg& m) -> a::Result<bool> {
    a::Trajectory q;
    q.instr_id = m.traj.instr_id;
    q.scan = m.traj.scan;
    if (m.path_ids.empty()) return o->Truth(m.traj);
    const a::NavGraph* graph = graphs->find(m.traj.scan);
    if (graph == nullptr) return a::Status::NotFound("unknown scan " + m.traj.scan);
    const int final_vp = graph->index_of(m.path_ids.back());
    if (final_vp < 0) return a::Status::NotFound("unknown viewpoint " + m.path_ids.back());
    q.path = {final_vp};
    return o->Truth(q);
  };
  lo->gold_seed = a::SplitMix64(cfg.seed() ^ 0x60'1dULL);
  return a::Status::Ok();
}

// What the configuration asks for, checked before the checkpoint is loaded (a bad value exits 2).
struct LearnerPlan {
  a::adapt::AdaptConfig ac;
  a::adapt::SamplingConfig sc;
  a::LearnerOptions lo;
  a::dds::NodeOptions node;
  std::unique_ptr<GoldData> gold;
};

a::Result<LearnerPlan> Plan(const a::app::ProcessMain& pm) {
  const a::proto::Deployment& cfg = pm.cfg();
  const a::proto::Learner& lc = cfg.learner();
  LearnerPlan p;
  p.ac = a::config::ToAdaptConfig(lc.adaptation());
  p.sc = a::config::ToSamplingConfig(lc.sampling(), cfg.seed());
  {
    a::proto::Learner given = lc;  // atena+'s recipe fills only what no file or flag set
    a::config::KeepGiven(&given, "learner.", pm.flags().origins());
    a::config::ApplyRecipe(given, &p.ac, &p.sc);
  }
  p.lo = a::ToLearnerOptions(lc);
  if (p.lo.gold_rate > 0 && !pm.print_config()) ATENA_RETURN_IF_ERROR(SetUpGold(cfg, &p.lo, &p.gold));
  if (lc.durable())
    p.lo.journal_dir =
        a::config::PathOrDefault(lc.journal_dir(), cfg.state_dir(), "learner-" + p.lo.learner_id);
  ATENA_RETURN_IF_ERROR(a::adapt::ValidateAdaptConfig(p.ac));
  ATENA_RETURN_IF_ERROR(a::adapt::ValidateSamplingConfig(p.sc));
  ATENA_RETURN_IF_ERROR(a::ValidateLearnerOptions(p.lo));
  if (!lc.state_file().empty() && p.lo.model_per_agent)
    return a::Status::InvalidArgument("--state works with the shared model only");
  ATENA_ASSIGN_OR_RETURN(p.node, pm.NodeOptionsFor(p.lo.learner_id));
  return p;
}

// --fresh moves an existing journal aside; --state seeds a shared model whose journal is empty
// (the journal, when it has anything, is the newer truth). Nothing to resume: nullopt.
a::Result<std::optional<a::LearnerState>> ResumeFrom(const a::proto::Learner& lc, const LearnerPlan& p,
                                                     const a::LoadedPolicy& loaded) {
  const std::string& dir = p.lo.journal_dir;
  if (lc.fresh() && !dir.empty() && std::filesystem::exists(dir)) {
    std::error_code ec;
    std::filesystem::remove_all(dir + ".previous", ec);
    std::filesystem::rename(dir, dir + ".previous", ec);
    if (ec) return a::Status::IoError(dir + ": cannot move the journal aside: " + ec.message());
  }
  std::error_code ec_unused;
  const bool journal_has_state =
      !dir.empty() && (std::filesystem::exists(dir + "/snapshot.pb") ||
                       std::filesystem::file_size(dir + "/wal.log", ec_unused) > 8);
  const std::string& state_file = lc.state_file();
  if (state_file.empty() || !std::filesystem::exists(state_file) || journal_has_state)
    return std::optional<a::LearnerState>();
  ATENA_ASSIGN_OR_RETURN_WITH(a::LearnerState state, a::LoadLearnerState(state_file), "--state");
  ATENA_RETURN_IF_ERROR(a::CheckStateFits(state, state_file, loaded, lc.checkpoint(), p.ac.method));
  return std::optional<a::LearnerState>(std::move(state));
}

// The learner's DDS endpoints; the writers are kept to flush them before they go.
struct LearnerDds {
  std::unique_ptr<a::dds::Node> node;
  a::dds::DdsReader<a::TrajectoryMsg>* trajectories = nullptr;
  a::dds::DdsReader<a::LabelMsg>* labels = nullptr;
  a::dds::DdsWriter<a::LabelRequestMsg>* requests = nullptr;
  a::dds::DdsWriter<a::WeightsMsg>* weights = nullptr;
  a::dds::DdsWriter<a::AckMsg>* acks = nullptr;
  a::dds::DdsWriter<a::LabelAckMsg>* label_acks = nullptr;
  a::LearnerPorts ports;
};

a::Result<LearnerDds> OpenEndpoints(const LearnerPlan& p) {
  LearnerDds d;
  ATENA_ASSIGN_OR_RETURN(d.node, a::dds::Node::Create(p.node));
  a::dds::Node* n = d.node.get();
  ATENA_ASSIGN_OR_RETURN(d.trajectories, a::dds::DdsReader<a::TrajectoryMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.labels, a::dds::DdsReader<a::LabelMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.requests, a::dds::DdsWriter<a::LabelRequestMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.weights, a::dds::DdsWriter<a::WeightsMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.acks, a::dds::DdsWriter<a::AckMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(d.label_acks, a::dds::DdsWriter<a::LabelAckMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(auto status, a::dds::DdsWriter<a::StatusMsg>::Create(n));
  ATENA_ASSIGN_OR_RETURN(auto peers, a::dds::DdsReader<a::StatusMsg>::Create(n));
  d.ports = {d.trajectories, d.labels, d.requests, d.weights, d.acks, d.label_acks, status, peers};
  return d;
}

// The last acks, label acks and weights may still be in flight (--exit-after returns right after
// the last update): deleting the writers now would lose them. A reader that is gone costs at most
// the timeout, once.
void FlushWriters(const LearnerDds& d, const std::string& id) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  auto left = [&] {
    return std::max(0.0, std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count());
  };
  for (a::Status f : {d.acks->Flush(left()), d.label_acks->Flush(left()), d.weights->Flush(left()),
                      d.requests->Flush(left())})
    if (!f.ok()) spdlog::warn("{}: {}", id, f.message());
}

nlohmann::json CountersJson(const a::LearnerStats& s, const std::string& id, const std::string& method) {
  return {{"learner_id", id},
          {"method", method},
          {"received", s.received},
          {"rejected", s.rejected},
          {"decode_rejected", s.decode_rejected},
          {"self_labeled", s.self_labeled},
          {"human_requested", s.human_requested},
          {"human_answered", s.human_answered},
          {"timeouts_self", s.timeouts_self},
          {"timeouts_skipped", s.timeouts_skipped},
          {"labels_rejected", s.labels_rejected},
          {"labels_unmatched", s.labels_unmatched},
          {"duplicate_trajectories", s.duplicate_trajectories},
          {"duplicate_labels", s.duplicate_labels},
          {"replayed", s.replayed},
          {"epoch", s.epoch},
          {"pending_human", s.pending_human},
          {"updates", s.updates},
          {"weights_published", s.weights_published},
          {"weights_republished", s.weights_republished},
          {"publish_errors", s.publish_errors},
          {"weights_bytes", s.weights_bytes},
          {"episodes_per_s", s.episodes_per_s()},
          {"adapt_ms_mean", s.received ? s.adapt_ms_total / static_cast<double>(s.received) : 0.0},
          {"human_share", s.human_share()},
          {"rollbacks", s.rollbacks},
          {"self_gated", s.self_gated},
          {"gold_episodes", s.gold_episodes},
          {"gold_requested", s.gold_requested},
          {"gold_answered", s.gold_answered},
          {"gold_timeouts", s.gold_timeouts},
          {"gold_unknown", s.gold_unknown},
          {"labels_dropped", s.labels_dropped},
          {"unanswered", s.unanswered}};
}

nlohmann::json LabelersJson(const a::LearnerService& learner, bool filter_on) {
  nlohmann::json per = nlohmann::json::object();
  for (const auto& [id, ls] : learner.labelers())
    per[id] = {{"gold_checked", ls.gold_checked},
               {"gold_correct", ls.gold_correct},
               {"gold_accuracy", ls.gold_checked ? nlohmann::json(ls.gold_accuracy()) : nlohmann::json()},
               {"labels_received", ls.received},
               {"labels_applied", ls.applied},
               {"labels_dropped", ls.dropped},
               {"filtered", filter_on && ls.below}};
  return per;
}

// The summary and the shared model's state file (--state), and one line on stdout.
a::Status Report(const a::app::ProcessMain& pm, const LearnerPlan& p, const LearnerDds& dds,
                 const a::LearnerService& learner, const a::LoadedPolicy& loaded) {
  const a::proto::Learner& lc = pm.cfg().learner();
  const std::string& id = p.lo.learner_id;
  a::LearnerStats s = learner.stats();
  s.decode_rejected = dds.trajectories->rejected();
  s.labels_rejected += dds.labels->rejected();
  nlohmann::json out = CountersJson(s, id, a::adapt::MethodName(p.ac.method));
  nlohmann::json by_reason = nlohmann::json::object();
  for (const auto& [name, n] : learner.rejected_counters()) by_reason[name] = n;
  out["rejected_by_reason"] = by_reason;
  out["labelers"] = LabelersJson(learner, lc.labeler_filter() != a::proto::Learner::OFF);
  if (const a::LearnerCore* shared = learner.model(a::kSharedModelId)) {
    out["version"] = shared->version();
    if (!lc.state_file().empty())
      ATENA_RETURN_IF_ERROR(a::SaveLearnerState(lc.state_file(), *shared, loaded.tokenizer, loaded.meta, id,
                                                a::kSharedModelId, learner.episodes_routed(a::kSharedModelId))
                                .WithContext("--state"));
  }
  std::printf(
      "%s: %ld trajectories (%ld rejected), %ld self-labeled, %ld human (%ld answered, %ld timed out), "
      "%ld updates, %.1f episodes/s\n",
      id.c_str(), s.received, s.rejected + s.decode_rejected, s.self_labeled, s.human_requested,
      s.human_answered, s.timeouts_self + s.timeouts_skipped, s.updates, s.episodes_per_s());
  return a::WriteJsonFile(
      a::config::PathOrDefault(lc.summary(), pm.cfg().state_dir(), "atena-learner-" + id + ".summary.json"),
      out, 2);
}

a::Status Run(a::app::ProcessMain& pm, LearnerPlan& p) {
  const a::proto::Learner& lc = pm.cfg().learner();
  ATENA_RETURN_IF_ERROR(pm.StartLogging("learner"));
  ATENA_ASSIGN_OR_RETURN(auto loaded, a::LoadCheckpoint(lc.checkpoint()));
  if (p.ac.use_pretrained_head) {
    p.lo.pretrained_head = loaded.self_head_params();
    if (p.lo.pretrained_head == nullptr)
      spdlog::warn(
          "learner: {} has no trained self head (atena-train-head adds one): SAL starts from the fresh head",
          lc.checkpoint());
  }
  ATENA_ASSIGN_OR_RETURN(auto resume, ResumeFrom(lc, p, loaded));
  ATENA_ASSIGN_OR_RETURN(LearnerDds dds, OpenEndpoints(p));
  ATENA_ASSIGN_OR_RETURN(
      auto learner, a::LearnerService::Create(resume ? *resume->policy.policy : *loaded.policy, p.ac, p.sc,
                                              dds.ports, p.lo));
  const std::string& id = p.lo.learner_id;
  if (resume) {
    ATENA_RETURN_IF_ERROR(learner->ResumeShared(*resume).WithContext("--state"));
    spdlog::info("{}: resumed from {} at weights v{} after {} routed episodes", id, lc.state_file(),
                 resume->weights_version, resume->episodes_routed);
  }
  spdlog::info("{}: method {} on domain {}, waiting for trajectories", id, a::adapt::MethodName(p.ac.method),
               p.node.domain_id);
  learner->Run(pm.stop());
  spdlog::info("{}: stopping (signal {})", id, pm.signal());
  FlushWriters(dds, id);
  return Report(pm, p, dds, *learner, loaded);
}

}  // namespace

int main(int argc, char** argv) {
  atena::app::ProcessMain pm("atena-learner", "ATENA learner: test-time adaptation service over DDS");
  if (auto code = pm.Parse(kLearnerFlags, argc, argv)) return *code;
  auto plan = Plan(pm);
  if (!plan.ok()) return pm.Exit(plan.status());
  if (pm.print_config()) return pm.PrintConfig({"dds", "log", "learner"});
  if (pm.cfg().learner().checkpoint().empty())
    return pm.Exit(atena::Status::InvalidArgument("no checkpoint: give --checkpoint or learner.checkpoint"));
  return pm.Exit(Run(pm, *plan));
}
