// atena-predict: writes R2R/REVERIE submission-format predictions of a reference agent
// (reference path or seeded random walk), for atena-eval and as a floor beside learned policies.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/baselines/reference_agents.h"
#include "common/core/json_file.h"

int main(int argc, char** argv) {
  CLI::App app{"Write predictions of a reference agent in the R2R submission format"};
  std::string connectivity, episodes_path, out, agent_name = "random", task_name = "r2r";
  atena::RandomWalkOptions opt;
  app.add_option("--connectivity", connectivity,
                 "Connectivity directory (scans.txt + <scan>_connectivity.json)")
      ->required();
  app.add_option("--episodes", episodes_path, "R2R_<split>.json or REVERIE_<split>.json")->required();
  app.add_option("--out", out, "Output predictions JSON file")->required();
  std::string bbox;
  app.add_option("--agent", agent_name, "reference | random | heuristic")->capture_default_str();
  app.add_option("--bbox", bbox, "Object boxes (BBox dir or BBoxes.json): needed by heuristic");
  app.add_option("--task", task_name, "r2r | reverie")->capture_default_str();
  app.add_option("--seed", opt.seed, "Random-walk seed")->capture_default_str();
  app.add_option("--min-steps", opt.min_steps, "Fewest random-walk moves")->capture_default_str();
  app.add_option("--max-steps", opt.max_steps, "Most random-walk moves")->capture_default_str();
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;

  auto fail = [](const atena::Status& st) { return atena::app::Fail("atena-predict", st); };
  auto agent = atena::ParseReferenceAgent(agent_name);
  if (!agent.ok()) return fail(atena::Status::InvalidArgument("--agent: " + agent.message()));
  auto task = atena::ParseTask(task_name);
  if (!task.ok()) return fail(atena::Status::InvalidArgument("--task: " + task.message()));
  auto eps = atena::LoadEpisodes(episodes_path, *task);
  if (!eps.ok()) return fail(eps.status());
  std::vector<std::string> scans;
  for (const auto& p : eps->paths) scans.push_back(p.scan);
  auto graphs = atena::GraphSet::LoadDir(connectivity, scans);
  if (!graphs.ok()) return fail(graphs.status());
  atena::ObjectIndex objects;
  if (!bbox.empty()) {
    auto o = atena::ObjectIndex::Load(bbox, scans);
    if (!o.ok()) return fail(o.status());
    objects = std::move(o).value();
  }
  auto preds = atena::RunReferenceAgent(*agent, *graphs, *eps, opt, bbox.empty() ? nullptr : &objects);
  if (!preds.ok()) return fail(preds.status());
  auto st = atena::WriteJsonFile(out, atena::PredictionsToJson(*preds));
  if (!st.ok()) return fail(st);
  std::cerr << "atena-predict: wrote " << preds->size() << " predictions to " << out << "\n";
  return atena::app::kExitOk;
}
