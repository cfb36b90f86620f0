// atena-eval: scores a predictions file with the DUET metrics and prints one JSON object.
// Exit codes: 0 scored, 1 bad data (message on stderr), 2 bad usage (common/app/exit_codes.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/metrics/eval_files.h"
#include "common/metrics/evaluator.h"

int main(int argc, char** argv) {
  CLI::App app{"Score VLN predictions (R2R or REVERIE) with the DUET metrics; prints one JSON object."};
  atena::EvalFiles files;
  std::string task = "r2r";
  bool per_episode = false, line = false;
  app.add_option("--connectivity", files.connectivity_dir, "Directory of <scan>_connectivity.json files")
      ->required();
  app.add_option("--episodes", files.episodes, "R2R_<split>.json or REVERIE_<split>.json")->required();
  app.add_option("--predictions", files.predictions,
                 "Predictions [{instr_id, trajectory, predObjId? (or DUET's pred_objid)}]")
      ->required();
  app.add_option("--task", task, "r2r or reverie")->check(CLI::IsMember({"r2r", "reverie"}));
  app.add_option("--bbox", files.bbox, "REVERIE object boxes: BBox directory or BBoxes.json");
  app.add_flag("--per-episode", per_episode, "Add an 'episodes' array with every prediction's scores");
  app.add_flag("--line", line, "Print one aligned text line (metric value ...) instead of JSON");
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  files.task = *atena::ParseTask(task);
  if (files.task == atena::Task::kReverie && files.bbox.empty()) {
    return atena::app::Fail("atena-eval", atena::Status::InvalidArgument("--task reverie needs --bbox"));
  }

  auto result = atena::EvaluateFiles(files);
  // Whatever the files hold is data: a bad file is a data error (1) whatever its status code.
  if (!result.ok()) {
    atena::app::Fail("atena-eval", result.status());
    return atena::app::kExitRuntime;
  }
  const nlohmann::json j = atena::EvalResultToJson(*result, per_episode);
  if (line) {
    for (const std::string& m : atena::HeadlineMetricNames(files.task))
      std::printf("%s %6.2f  ", m.c_str(), j[m].get<double>());
    std::printf("(%d episodes)\n", j["count"].get<int>());
    return atena::app::kExitOk;
  }
  std::cout << j.dump() << "\n";
  return atena::app::kExitOk;
}
