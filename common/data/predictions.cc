#include "common/data/predictions.h"

#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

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
    // REVERIE's submission key is predObjId; DUET's in-memory results (what its evaluation
    // reads) call it pred_objid. Either is taken; both must then agree.
    std::optional<int> obj;
    for (const char* key : {"predObjId", "pred_objid"}) {
      if (!e.contains(key) || e[key].is_null()) continue;
      const auto& v = e[key];
      if (!v.is_number_integer()) return bad(std::string("'") + key + "' is not an integer");
      // As int64 first: get<int>() would wrap 2^32+5 into 5.
      const long long n = v.get<long long>();
      if (n < std::numeric_limits<int>::min() || n > std::numeric_limits<int>::max())
        return bad(std::string("'") + key + "' " + v.dump() + " is out of range");
      if (obj && *obj != static_cast<int>(n))
        return bad("'predObjId' " + std::to_string(*obj) + " and 'pred_objid' " + std::to_string(n) +
                   " differ");
      obj = static_cast<int>(n);
    }
    if (obj) p.pred_obj_id = *obj;
    out.push_back(std::move(p));
  }
  return out;
}

Result<std::vector<Prediction>> LoadPredictions(const std::string& path) {
  ATENA_ASSIGN_OR_RETURN(auto j, ReadJsonFile(path));
  return ParsePredictions(j, path);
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
