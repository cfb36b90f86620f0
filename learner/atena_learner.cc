// atena-learner: owns the adaptation engine. Receives trajectories over DDS, routes each episode
// (self-prediction head, or a person through a LabelRequest), applies the method's update and
// publishes the new Weights; runs until SIGINT/SIGTERM. Method and hyperparameters as atena-bench.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>

#include "common/app/logging.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "learner/learner_service.h"
#include "learner/learner_state.h"

namespace {
int Fail(const std::string& m) {
  std::cerr << "atena-learner: " << m << "\n";
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA learner: test-time adaptation service over DDS"};
  std::string checkpoint, method = "atena", sampling_name = "uncertainty", on_timeout = "self", summary_out,
                          state_file;
  atena::adapt::AdaptConfig ac;
  atena::adapt::SamplingConfig sc;
  atena::LearnerOptions lo;
  atena::app::DdsFlags ddsf;
  atena::app::LogFlags logf;
  uint64_t seed = 1;
  app.add_option("--checkpoint", checkpoint, "Pre-trained policy (the agents' checkpoint)")->required();
  app.add_option("--method", method, "base | tent | fstta | tent-al | fstta-al | meo-al | atena")
      ->capture_default_str();
  atena::app::AddAdaptFlags(app, &ac);
  app.add_option("--sampling", sampling_name, "uncertainty | random | consecutive | all | none")
      ->capture_default_str();
  app.add_option("--fraction", sc.fraction, "random/consecutive share of episodes")->capture_default_str();
  app.add_option("--expected-episodes", sc.total_episodes, "consecutive: length of the stream")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--seed", seed, "Experiment seed (as atena-bench --seeds): seeds the feedback sampler")
      ->capture_default_str();
  app.add_option("--id", lo.learner_id, "Learner id")->capture_default_str();
  app.add_flag("--model-per-agent", lo.model_per_agent, "One model per agent instead of one shared model");
  app.add_option("--label-timeout", lo.label_timeout_s, "Seconds a human-routed episode waits for its label")
      ->capture_default_str();
  app.add_option("--on-timeout", on_timeout, "self (use the self label) | skip (no update)")
      ->capture_default_str();
  app.add_option("--summary", summary_out, "Write the counters and throughput as JSON on exit");
  app.add_option("--exit-after", lo.exit_after,
                 "Exit once this many trajectories are finished (0 = run until SIGINT/SIGTERM)")
      ->capture_default_str();
  app.add_option("--state", state_file,
                 "Shared model: resume from this file when it exists, save the adapted policy there on exit");
  atena::app::AddDdsFlags(app, &ddsf);
  atena::app::AddLogFlags(app, &logf);
  CLI11_PARSE(app, argc, argv);

  auto st = atena::app::SetupLogging("learner", logf.level, logf.file);
  if (!st.ok()) return Fail(st.message());
  auto m = atena::adapt::ParseMethod(method);
  if (!m.ok()) return Fail("--method: " + m.message());
  ac.method = *m;
  auto sk = atena::adapt::ParseSampling(sampling_name);
  if (!sk.ok()) return Fail("--sampling: " + sk.message());
  sc.kind = *sk;
  sc.delta = ac.delta;
  sc.seed = atena::SeedsFor(seed).sampling;
  if (on_timeout != "self" && on_timeout != "skip") return Fail("--on-timeout must be self or skip");
  lo.timeout_to_self = on_timeout == "self";

  if (!state_file.empty() && lo.model_per_agent) return Fail("--state works with the shared model only");
  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.message());
  std::optional<atena::LearnerState> resume;
  if (!state_file.empty() && std::filesystem::exists(state_file)) {
    auto state = atena::LoadLearnerState(state_file);
    if (!state.ok()) return Fail("--state: " + state.message());
    st = atena::CheckStateFits(*state, state_file, *loaded, checkpoint, ac.method);
    if (!st.ok()) return Fail(st.message());
    resume = std::move(state).value();
  }
  auto nopt = atena::app::ResolveDds(ddsf, "atena-learner " + lo.learner_id);
  if (!nopt.ok()) return Fail(nopt.message());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.message());
  auto tr = atena::dds::DdsReader<atena::TrajectoryMsg>::Create(node->get());
  auto lr = atena::dds::DdsReader<atena::LabelMsg>::Create(node->get());
  auto rw = atena::dds::DdsWriter<atena::LabelRequestMsg>::Create(node->get());
  auto ww = atena::dds::DdsWriter<atena::WeightsMsg>::Create(node->get());
  auto aw = atena::dds::DdsWriter<atena::AckMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  auto pr = atena::dds::DdsReader<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s :
       {tr.status(), lr.status(), rw.status(), ww.status(), aw.status(), sw.status(), pr.status()})
    if (!s.ok()) return Fail(s.message());
  atena::LearnerPorts ports{*tr, *lr, *rw, *ww, *aw, *sw, *pr};
  auto learner =
      atena::LearnerService::Create(resume ? *resume->policy.policy : *loaded->policy, ac, sc, ports, lo);
  if (!learner.ok()) return Fail(learner.message());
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
                     {"pending_human", s.pending_human},
                     {"updates", s.updates},
                     {"weights_published", s.weights_published},
                     {"weights_republished", s.weights_republished},
                     {"publish_errors", s.publish_errors},
                     {"weights_bytes", s.weights_bytes},
                     {"episodes_per_s", s.episodes_per_s()},
                     {"adapt_ms_mean", s.received ? s.adapt_ms_total / static_cast<double>(s.received) : 0.0},
                     {"human_share", s.human_share()}};
  if (const atena::LearnerCore* shared = (*learner)->model("shared")) {
    out["version"] = shared->version();
    if (!state_file.empty()) {
      st = atena::SaveLearnerState(state_file, *shared, loaded->tokenizer, loaded->meta, lo.learner_id,
                                   "shared", (*learner)->episodes_routed("shared"));
      if (!st.ok()) return Fail("--state: " + st.message());
    }
  }
  std::printf(
      "%s: %ld trajectories (%ld rejected), %ld self-labeled, %ld human (%ld answered, %ld timed out), "
      "%ld updates, %.1f episodes/s\n",
      lo.learner_id.c_str(), s.received, s.rejected + s.decode_rejected, s.self_labeled, s.human_requested,
      s.human_answered, s.timeouts_self + s.timeouts_skipped, s.updates, s.episodes_per_s());
  if (!summary_out.empty()) {
    st = atena::WriteJsonFile(summary_out, out, 2);
    if (!st.ok()) return Fail(st.message());
  }
  return 0;
}
