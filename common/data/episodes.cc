#include "common/data/episodes.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "common/core/json_file.h"

namespace atena {

const char* TaskName(Task t) { return t == Task::kR2R ? "r2r" : "reverie"; }

Result<Task> ParseTask(const std::string& s) {
  if (s == "r2r" || s == "R2R") return Task::kR2R;
  if (s == "reverie" || s == "REVERIE") return Task::kReverie;
  return Status::InvalidArgument("unknown task '" + s + "' (expected r2r or reverie)");
}

const Episode* EpisodeSet::find(const std::string& instr_id) const {
  auto it = by_instr_id.find(instr_id);
  return it == by_instr_id.end() ? nullptr : &episodes[it->second];
}

namespace {

Status ParsePathEntry(const nlohmann::json& e, Task task, PathEntry* out) {
  if (!e.is_object()) return Status::Corruption("not an object");
  auto need = [&](const char* key) -> Status {
    return e.contains(key) ? Status::Ok() : Status::Corruption(std::string("missing field '") + key + "'");
  };
  ATENA_RETURN_IF_ERROR(need("scan"));
  ATENA_RETURN_IF_ERROR(need("path"));
  ATENA_RETURN_IF_ERROR(need("instructions"));
  ATENA_RETURN_IF_ERROR(need("path_id"));
  if (!e["scan"].is_string()) return Status::Corruption("'scan' is not a string");
  out->scan = e["scan"].get<std::string>();
  if (!e["path_id"].is_number_integer()) return Status::Corruption("'path_id' is not an integer");
  out->path_id = e["path_id"].get<int>();
  if (!e["path"].is_array() || e["path"].empty())
    return Status::Corruption("'path' is not a non-empty array");
  for (const auto& v : e["path"]) {
    if (!v.is_string()) return Status::Corruption("'path' holds a non-string viewpoint");
    out->path.push_back(v.get<std::string>());
  }
  if (!e["instructions"].is_array() || e["instructions"].empty())
    return Status::Corruption("'instructions' is not a non-empty array");
  for (const auto& s : e["instructions"]) {
    if (!s.is_string()) return Status::Corruption("'instructions' holds a non-string");
    out->instructions.push_back(s.get<std::string>());
  }
  if (e.contains("heading")) {
    if (!e["heading"].is_number() || !std::isfinite(e["heading"].get<double>()))
      return Status::Corruption("'heading' is not a finite number");
    out->heading = e["heading"].get<double>();
  }
  if (e.contains("distance")) {
    if (!e["distance"].is_number()) return Status::Corruption("'distance' is not a number");
    out->distance = e["distance"].get<double>();
  } else if (task == Task::kR2R) {
    return Status::Corruption("missing field 'distance'");
  }
  if (task == Task::kReverie) {
    ATENA_RETURN_IF_ERROR(need("objId"));
    if (!e["objId"].is_number_integer()) return Status::Corruption("'objId' is not an integer");
    out->obj_id = e["objId"].get<int>();
    if (e.contains("id")) {
      if (!e["id"].is_string()) return Status::Corruption("'id' is not a string");
      out->id = e["id"].get<std::string>();
    } else {
      out->id = std::to_string(out->path_id) + "_" + std::to_string(out->obj_id);
    }
  }
  return Status::Ok();
}

}  // namespace

Result<EpisodeSet> ParseEpisodes(const nlohmann::json& j, Task task, const std::string& source) {
  if (!j.is_array()) return Status::Corruption(source + ": expected a JSON array of episodes");
  EpisodeSet set;
  set.task = task;
  set.paths.reserve(j.size());
  for (size_t i = 0; i < j.size(); ++i) {
    PathEntry p;
    Status st = ParsePathEntry(j[i], task, &p);
    if (!st.ok()) {
      std::string which =
          j[i].is_object() && j[i].contains("path_id") ? " (path_id " + j[i]["path_id"].dump() + ")" : "";
      return st.WithContext(source + ": entry " + std::to_string(i) + which);
    }
    const std::string prefix = task == Task::kR2R ? std::to_string(p.path_id) : p.id;
    for (size_t k = 0; k < p.instructions.size(); ++k) {
      Episode ep;
      ep.instr_id = prefix + "_" + std::to_string(k);
      ep.scan = p.scan;
      ep.path = p.path;
      ep.heading = p.heading;
      ep.instruction = p.instructions[k];
      ep.obj_id = p.obj_id;
      ep.path_index = static_cast<int>(set.paths.size());
      if (!set.by_instr_id.emplace(ep.instr_id, static_cast<int>(set.episodes.size())).second)
        return Status::Corruption(source + ": entry " + std::to_string(i) + ": duplicate instr_id " +
                                  ep.instr_id);
      set.episodes.push_back(std::move(ep));
    }
    set.paths.push_back(std::move(p));
  }
  return set;
}

Result<EpisodeSet> LoadEpisodes(const std::string& path, Task task) {
  ATENA_ASSIGN_OR_RETURN(auto j, ReadJsonFile(path));
  return ParseEpisodes(j, task, path);
}

nlohmann::json EpisodesToJson(const std::vector<PathEntry>& paths, Task task) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& p : paths) {
    nlohmann::json e;
    e["scan"] = p.scan;
    e["path_id"] = p.path_id;
    e["path"] = p.path;
    e["heading"] = p.heading;
    e["instructions"] = p.instructions;
    e["distance"] = p.distance;
    if (task == Task::kReverie) {
      e["objId"] = p.obj_id;
      e["id"] = p.id.empty() ? std::to_string(p.path_id) + "_" + std::to_string(p.obj_id) : p.id;
    }
    out.push_back(std::move(e));
  }
  return out;
}

EpisodeSet FirstInstructionPerPath(const EpisodeSet& set) {
  EpisodeSet out;
  out.task = set.task;
  out.paths = set.paths;
  std::set<std::pair<std::string, int>> seen;
  for (const auto& e : set.episodes) {
    if (!seen.insert({e.scan, set.paths[e.path_index].path_id}).second) continue;
    out.by_instr_id[e.instr_id] = static_cast<int>(out.episodes.size());
    out.episodes.push_back(e);
  }
  return out;
}

}  // namespace atena
