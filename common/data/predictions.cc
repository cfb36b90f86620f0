#include "common/data/predictions.h"

#include <nlohmann/json.hpp>

#include "common/core/json_file.h"

namespace atena {

Result<std::vector<Prediction>> ParsePredictions(const nlohmann::json& j, const std::string& source) {
  if (!j.is_array()) return Status::Corruption(source + ": expected a JSON array of predictions");
  std::vector<Prediction> out;
  out.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    const auto& e = j[i];
    auto bad = [&](const std::string& what) {
      std::string id =
          e.is_object() && e.contains("instr_id") ? " (instr_id " + e["instr_id"].dump() + ")" : "";
      return Status::Corruption(source + ": prediction " + std::to_string(i) + id + ": " + what);
    };
    if (!e.is_object()) return bad("not an object");
    Prediction p;
    if (!e.contains("instr_id")) return bad("missing 'instr_id'");
    // Some tools write instr_id as a number; accept it but keep the string form.
    if (e["instr_id"].is_string())
      p.instr_id = e["instr_id"].get<std::string>();
    else if (e["instr_id"].is_number_integer())
      p.instr_id = std::to_string(e["instr_id"].get<long long>());
    else
      return bad("'instr_id' is not a string");
    if (!e.contains("trajectory") || !e["trajectory"].is_array()) return bad("missing array 'trajectory'");
    for (const auto& step : e["trajectory"]) {
      // [vp, heading, elevation] per the submission format; a bare viewpoint string is also accepted.
      if (step.is_array() && !step.empty() && step[0].is_string())
        p.trajectory.push_back(step[0].get<std::string>());
      else if (step.is_string())
        p.trajectory.push_back(step.get<std::string>());
      else
        return bad("trajectory step " + step.dump() + " is not [viewpoint, heading, elevation]");
    }
    if (e.contains("predObjId") && !e["predObjId"].is_null()) {
      if (!e["predObjId"].is_number_integer()) return bad("'predObjId' is not an integer");
      p.pred_obj_id = e["predObjId"].get<int>();
    }
    out.push_back(std::move(p));
  }
  return out;
}

Result<std::vector<Prediction>> LoadPredictions(const std::string& path) {
  auto j = ReadJsonFile(path);
  if (!j.ok()) return j.status();
  return ParsePredictions(*j, path);
}

nlohmann::json PredictionsToJson(const std::vector<Prediction>& preds) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& p : preds) {
    nlohmann::json e;
    e["instr_id"] = p.instr_id;
    nlohmann::json traj = nlohmann::json::array();
    for (const auto& vp : p.trajectory) traj.push_back({vp, 0.0, 0.0});
    e["trajectory"] = traj;
    if (p.pred_obj_id >= 0) e["predObjId"] = p.pred_obj_id;
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace atena
