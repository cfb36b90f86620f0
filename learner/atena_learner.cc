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
#include "common/app/heap.h"
#include "common/app/logging.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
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

int Fail(const atena::Status& s) { return atena::app::Fail("atena-learner", s); }
int Fail(const std::string& m) { return Fail(atena::Status::Error(m)); }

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

}  // namespace

int main(int argc, char** argv) {
  atena::app::BoundHeapGrowth();
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA learner: test-time adaptation service over DDS"};
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, kLearnerFlags); !st.ok()) return Fail(st);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  const atena::proto::Learner& lc = cfg->learner();
  atena::adapt::AdaptConfig ac = atena::config::ToAdaptConfig(lc.adaptation());
  atena::adapt::SamplingConfig sc = atena::config::ToSamplingConfig(lc.sampling(), cfg->seed());
  {
    atena::proto::Learner given = lc;  // atena+'s recipe fills only what no file or flag set
    atena::config::KeepGiven(&given, "learner.", flags.origins());
    atena::config::ApplyRecipe(given, &ac, &sc);
  }
  atena::LearnerOptions lo = atena::ToLearnerOptions(lc);
  // Gold checks know the answer only with the dataset (the same success rule as atena-eval's).
  std::optional<atena::Dataset> gold_data;
  std::optional<atena::ScriptedOracle> gold_oracle;
  if (lo.gold_rate > 0 && !flags.print_config()) {
    if (cfg->data().world().empty() && cfg->data().connectivity().empty())
      return Fail(atena::Status::InvalidArgument(
          "--gold-rate > 0 needs the dataset: give --world DIR, or --connectivity with --train/--val (and "
          "--bbox for REVERIE)"));
    auto ds = atena::config::LoadData(cfg->data());
    if (!ds.ok()) return Fail(ds.status().WithContext("--gold-rate"));
    gold_data = std::move(ds).value();
    gold_oracle.emplace(&gold_data->graphs, gold_data->split(cfg->data().split()),
                        gold_data->objects_or_null(), atena::OracleConfig{});
    // Over DDS the path arrives as viewpoint ids (the indices are the agent's): only what the
    // success rule reads — the episode and the final viewpoint — is rebuilt.
    lo.gold_truth = [o = &*gold_oracle,
                     g = &gold_data->graphs](const atena::TrajectoryMsg& m) -> atena::Result<bool> {
      atena::Trajectory q;
      q.instr_id = m.traj.instr_id;
      q.scan = m.traj.scan;
      if (m.path_ids.empty()) return o->Truth(m.traj);
      const atena::NavGraph* graph = g->find(m.traj.scan);
      if (graph == nullptr) return atena::Status::NotFound("unknown scan " + m.traj.scan);
      const int final_vp = graph->index_of(m.path_ids.back());
      if (final_vp < 0) return atena::Status::NotFound("unknown viewpoint " + m.path_ids.back());
      q.path = {final_vp};
      return o->Truth(q);
    };
    lo.gold_seed = atena::SplitMix64(cfg->seed() ^ 0x60'1dULL);
  }
  if (lc.durable())
    lo.journal_dir =
        atena::config::PathOrDefault(lc.journal_dir(), cfg->state_dir(), "learner-" + lo.learner_id);
  for (const atena::Status& s : {atena::adapt::ValidateAdaptConfig(ac),
                                 atena::adapt::ValidateSamplingConfig(sc), atena::ValidateLearnerOptions(lo)})
    if (!s.ok()) return Fail(s);
  const std::string& checkpoint = lc.checkpoint();
  const std::string& state_file = lc.state_file();
  if (!state_file.empty() && lo.model_per_agent)
    return Fail(atena::Status::InvalidArgument("--state works with the shared model only"));
  if (flags.print_config()) return atena::app::PrintConfig("atena-learner", *cfg, {"dds", "log", "learner"});
  if (checkpoint.empty())
    return Fail(atena::Status::InvalidArgument("no checkpoint: give --checkpoint or learner.checkpoint"));
  if (auto st = atena::config::CreateStateDir(cfg->state_dir()); !st.ok()) return Fail(st);
  const std::string summary_out = atena::config::PathOrDefault(
      lc.summary(), cfg->state_dir(), "atena-learner-" + lo.learner_id + ".summary.json");
  const std::string method = atena::adapt::MethodName(ac.method);

  auto st = atena::app::SetupLogging("learner", cfg->log());
  if (!st.ok()) return Fail(st);

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.status());
  if (ac.use_pretrained_head) {
    lo.pretrained_head = loaded->self_head_params();
    if (lo.pretrained_head == nullptr)
      spdlog::warn(
          "learner: {} has no trained self head (atena-train-head adds one): SAL starts from the fresh head",
          checkpoint);
  }
  if (lc.fresh() && !lo.journal_dir.empty() && std::filesystem::exists(lo.journal_dir)) {
    std::error_code ec;
    std::filesystem::remove_all(lo.journal_dir + ".previous", ec);
    std::filesystem::rename(lo.journal_dir, lo.journal_dir + ".previous", ec);
    if (ec)
      return Fail(
          atena::Status::IoError(lo.journal_dir + ": cannot move the journal aside: " + ec.message()));
  }
  std::optional<atena::LearnerState> resume;
  // The journal, when it has anything, is the newer truth: --state seeds only an empty one.
  std::error_code ec_unused;
  const bool journal_has_state =
      !lo.journal_dir.empty() && (std::filesystem::exists(lo.journal_dir + "/snapshot.pb") ||
                                  std::filesystem::file_size(lo.journal_dir + "/wal.log", ec_unused) > 8);
  if (!state_file.empty() && std::filesystem::exists(state_file) && !journal_has_state) {
    auto state = atena::LoadLearnerState(state_file);
    if (!state.ok()) return Fail("--state: " + state.message());
    st = atena::CheckStateFits(*state, state_file, *loaded, checkpoint, ac.method);
    if (!st.ok()) return Fail(st.message());
    resume = std::move(state).value();
  }
  auto nopt = atena::app::ToNodeOptions(cfg->dds(), "atena-learner " + lo.learner_id);
  if (!nopt.ok()) return Fail(nopt.status());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.status());
  auto tr = atena::dds::DdsReader<atena::TrajectoryMsg>::Create(node->get());
  auto lr = atena::dds::DdsReader<atena::LabelMsg>::Create(node->get());
  auto rw = atena::dds::DdsWriter<atena::LabelRequestMsg>::Create(node->get());
  auto ww = atena::dds::DdsWriter<atena::WeightsMsg>::Create(node->get());
  auto aw = atena::dds::DdsWriter<atena::AckMsg>::Create(node->get());
  auto law = atena::dds::DdsWriter<atena::LabelAckMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  auto pr = atena::dds::DdsReader<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s : {tr.status(), lr.status(), rw.status(), ww.status(), aw.status(),
                                 law.status(), sw.status(), pr.status()})
    if (!s.ok()) return Fail(s);
  atena::LearnerPorts ports{*tr, *lr, *rw, *ww, *aw, *law, *sw, *pr};
  auto learner =
      atena::LearnerService::Create(resume ? *resume->policy.policy : *loaded->policy, ac, sc, ports, lo);
  if (!learner.ok()) return Fail(learner.status());
  if (resume) {
    st = (*learner)->ResumeShared(*resume);
    if (!st.ok()) return Fail(st.message());
    spdlog::info("{}: resumed from {} at weights v{} after {} routed episodes", lo.learner_id, state_file,
                 resume->weights_version, resume->episodes_routed);
  }
  spdlog::info("{}: method {} on domain {}, waiting for trajectories", lo.learner_id, method,
               nopt->domain_id);
  (*learner)->Run(signals.flag());
  spdlog::info("{}: stopping (signal {})", lo.learner_id, signals.signal());
  // The last acks, label acks and weights may still be in flight (--exit-after returns right
  // after the last update): deleting the writers now would lose them. A reader that is gone
  // costs at most the timeout, once.
  {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    auto left = [&] {
      return std::max(0.0,
                      std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count());
    };
    for (atena::Status f :
         {(*aw)->Flush(left()), (*law)->Flush(left()), (*ww)->Flush(left()), (*rw)->Flush(left())})
      if (!f.ok()) spdlog::warn("{}: {}", lo.learner_id, f.message());
  }

  atena::LearnerStats s = (*learner)->stats();
  s.decode_rejected = (*tr)->rejected();
  s.labels_rejected += (*lr)->rejected();
  nlohmann::json out{{"learner_id", lo.learner_id},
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
  {
    nlohmann::json by_reason = nlohmann::json::object();
    for (const auto& [name, n] : (*learner)->rejected_counters()) by_reason[name] = n;
    out["rejected_by_reason"] = by_reason;
  }
  {
    nlohmann::json per = nlohmann::json::object();
    for (const auto& [id, ls] : (*learner)->labelers())
      per[id] = {{"gold_checked", ls.gold_checked},
                 {"gold_correct", ls.gold_correct},
                 {"gold_accuracy", ls.gold_checked ? nlohmann::json(ls.gold_accuracy()) : nlohmann::json()},
                 {"labels_received", ls.received},
                 {"labels_applied", ls.applied},
                 {"labels_dropped", ls.dropped},
                 {"filtered", lc.labeler_filter() != atena::proto::Learner::OFF && ls.below}};
    out["labelers"] = per;
  }
  if (const atena::LearnerCore* shared = (*learner)->model(atena::kSharedModelId)) {
    out["version"] = shared->version();
    if (!state_file.empty()) {
      st = atena::SaveLearnerState(state_file, *shared, loaded->tokenizer, loaded->meta, lo.learner_id,
                                   atena::kSharedModelId, (*learner)->episodes_routed(atena::kSharedModelId));
      if (!st.ok()) return Fail("--state: " + st.message());
    }
  }
  std::printf(
      "%s: %ld trajectories (%ld rejected), %ld self-labeled, %ld human (%ld answered, %ld timed out), "
      "%ld updates, %.1f episodes/s\n",
      lo.learner_id.c_str(), s.received, s.rejected + s.decode_rejected, s.self_labeled, s.human_requested,
      s.human_answered, s.timeouts_self + s.timeouts_skipped, s.updates, s.episodes_per_s());
  st = atena::WriteJsonFile(summary_out, out, 2);
  if (!st.ok()) return Fail(st);
  return atena::app::kExitOk;
}
