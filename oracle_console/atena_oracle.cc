// atena-oracle: the scripted oracle for automated benchmarks. Answers LabelRequests from ground
// truth (the same dataset the agent streams), after a latency drawn per episode, with an optional
// label-flip rate; runs until SIGINT/SIGTERM.
#include <CLI/CLI.hpp>
#include <iostream>

#include "common/app/logging.h"
#include "common/app/process_flags.h"
#include "common/app/signals.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/experiment.h"
#include "oracle_console/oracle_service.h"

namespace {
int Fail(const std::string& m) {
  std::cerr << "atena-oracle: " << m << "\n";
  return 1;
}
}  // namespace

int main(int argc, char** argv) {
  atena::app::SignalStop signals;  // first: before any thread
  CLI::App app{"ATENA scripted oracle: answers label requests from ground truth over DDS"};
  atena::app::DataFlags data;
  atena::app::DdsFlags ddsf;
  atena::app::LogFlags logf;
  atena::OracleConfig oc;
  atena::OracleServiceOptions oo;
  uint64_t seed = 1;
  std::string summary_out;
  atena::app::AddDataFlags(app, &data);
  app.add_option("--flip-rate", oc.flip_rate, "Probability that an answer is the wrong label")
      ->capture_default_str();
  app.add_option("--latency-mean", oc.latency_mean_s,
                 "Mean answer delay in seconds (exponential; 0 = immediate)")
      ->capture_default_str();
  app.add_option("--latency-max", oc.latency_max_s, "Cap on the answer delay in seconds")
      ->capture_default_str();
  app.add_option("--seed", seed, "Experiment seed (as atena-bench --seeds): seeds flips and delays")
      ->capture_default_str();
  app.add_option("--id", oo.labeler_id, "Labeler id")->capture_default_str();
  app.add_option("--summary", summary_out, "Write the counters as JSON on exit");
  atena::app::AddDdsFlags(app, &ddsf);
  atena::app::AddLogFlags(app, &logf);
  CLI11_PARSE(app, argc, argv);

  auto st = atena::app::SetupLogging("oracle", logf.level, logf.file);
  if (!st.ok()) return Fail(st.message());
  oc.seed = atena::SeedsFor(seed).oracle;
  st = atena::ValidateOracleConfig(oc);
  if (!st.ok()) return Fail(st.message());
  auto ds = atena::app::LoadData(data);
  if (!ds.ok()) return Fail(ds.message());

  auto nopt = atena::app::ResolveDds(ddsf, "atena-oracle " + oo.labeler_id);
  if (!nopt.ok()) return Fail(nopt.message());
  auto node = atena::dds::Node::Create(*nopt);
  if (!node.ok()) return Fail(node.message());
  auto rr = atena::dds::DdsReader<atena::LabelRequestMsg>::Create(node->get());
  auto lw = atena::dds::DdsWriter<atena::LabelMsg>::Create(node->get());
  auto sw = atena::dds::DdsWriter<atena::StatusMsg>::Create(node->get());
  for (const atena::Status& s : {rr.status(), lw.status(), sw.status()})
    if (!s.ok()) return Fail(s.message());
  auto run =
      atena::RunScriptedOracle(*ds, data.split, oc, oo, atena::OraclePorts{*rr, *lw, *sw}, signals.flag());
  if (!run.ok()) return Fail(run.message());
  const atena::OracleStats s = *run;
  std::printf("%s: %ld requests, %ld answered (%ld flipped), %ld withdrawn, %ld unanswerable\n",
              oo.labeler_id.c_str(), s.requests, s.answered, s.flipped, s.withdrawn, s.unknown);
  if (!summary_out.empty()) {
    st = atena::WriteJsonFile(summary_out,
                              {{"requests", s.requests},
                               {"answered", s.answered},
                               {"flipped", s.flipped},
                               {"withdrawn", s.withdrawn},
                               {"unknown", s.unknown},
                               {"rejected", s.rejected + (*rr)->rejected()}},
                              2);
    if (!st.ok()) return Fail(st.message());
  }
  return 0;
}
