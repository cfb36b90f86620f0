#include "common/data/objects.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "common/core/json_file.h"

namespace atena {

namespace fs = std::filesystem;

namespace {

const std::vector<ObjectView> kNoObjects;
const std::vector<std::string> kNoViewpoints;

std::string GoalKey(const std::string& scan, int obj_id) { return scan + "#" + std::to_string(obj_id); }

bool WantScan(const std::vector<std::string>& scans, const std::string& scan) {
  return scans.empty() || std::find(scans.begin(), scans.end(), scan) != scans.end();
}

// Splits "<scan>_<vp>" at the last underscore (viewpoint ids are hex; scan ids have no '_' in
// Matterport, but the last one is the safe split either way).
bool SplitKey(const std::string& key, std::string* scan, std::string* vp) {
  const auto pos = key.rfind('_');
  if (pos == std::string::npos || pos == 0 || pos + 1 == key.size()) return false;
  *scan = key.substr(0, pos);
  *vp = key.substr(pos + 1);
  return true;
}

}  // namespace

Status ObjectIndex::AddViewpoint(const std::string& scan, const std::string& vp, const nlohmann::json& rec,
                                 const std::string& source) {
  const nlohmann::json* objs = &rec;
  // Accept both {objId: {...}} and the per-viewpoint file shape {vp: {objId: {...}}}.
  if (rec.is_object() && rec.size() == 1 && rec.contains(vp)) objs = &rec[vp];
  if (!objs->is_object()) return Status::Corruption(source + ": viewpoint " + vp + ": expected an object");
  auto& list = at_[Key(scan, vp)];
  // Not a structured binding: the lambda below captures the key, which clang before 16 refuses.
  for (const auto& item : objs->items()) {
    const std::string& key = item.key();
    const nlohmann::json& o = item.value();
    auto bad = [&](const std::string& what) {
      return Status::Corruption(source + ": viewpoint " + vp + ", object " + key + ": " + what);
    };
    ObjectView ov;
    try {
      size_t used = 0;
      ov.obj_id = std::stoi(key, &used);
      if (used != key.size()) return bad("object id is not an integer");
    } catch (...) {
      return bad("object id is not an integer");
    }
    if (!o.is_object()) return bad("not an object");
    if (!o.contains("name") || !o["name"].is_string()) return bad("missing string 'name'");
    ov.name = o["name"].get<std::string>();
    if (!o.contains("visible_pos") || !o["visible_pos"].is_array()) return bad("missing array 'visible_pos'");
    for (const auto& v : o["visible_pos"]) {
      // As int64: a larger integer converted to int first could wrap into 0-35.
      if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() >= 36)
        return bad("visible_pos entry " + v.dump() + " is not a view index 0-35");
      ov.visible_pos.push_back(static_cast<int>(v.get<int64_t>()));
    }
    if (o.contains("bbox2d")) {
      if (!o["bbox2d"].is_array()) return bad("'bbox2d' is not an array");
      for (const auto& b : o["bbox2d"]) {
        if (!b.is_array() || b.size() != 4) return bad("bbox2d entry is not [x, y, w, h]");
        std::array<int, 4> box{};
        for (int k = 0; k < 4; ++k) {
          if (!b[k].is_number()) return bad("bbox2d entry has a non-number");
          // Checked before the conversion: a double outside int's range is undefined behaviour
          // (found by tests/fuzz/json_loaders_fuzz.cc: 7.8e75).
          const double x = b[k].get<double>();
          if (!(std::abs(x) <= 1e9)) return bad("bbox2d value " + b[k].dump() + " is not a pixel coordinate");
          box[k] = static_cast<int>(x);
        }
        ov.bbox2d.push_back(box);
      }
    }
    if (!ov.visible_pos.empty()) {
      auto& goals = goals_[GoalKey(scan, ov.obj_id)];
      if (std::find(goals.begin(), goals.end(), vp) == goals.end()) {
        goals.insert(std::upper_bound(goals.begin(), goals.end(), vp), vp);
      }
    }
    list.push_back(std::move(ov));
  }
  std::sort(list.begin(), list.end(),
            [](const ObjectView& a, const ObjectView& b) { return a.obj_id < b.obj_id; });
  return Status::Ok();
}

Result<ObjectIndex> ObjectIndex::Load(const std::string& path, const std::vector<std::string>& scans) {
  ObjectIndex idx;
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(path, ec)) {
      if (entry.path().extension() != ".json") continue;
      files.push_back(entry.path());
    }
    if (ec) return Status::IoError(path + ": cannot list directory (" + ec.message() + ")");
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      std::string scan, vp;
      if (!SplitKey(f.stem().string(), &scan, &vp))
        return Status::Corruption(f.string() + ": file name is not <scan>_<viewpoint>.json");
      if (!WantScan(scans, scan)) continue;
      ATENA_ASSIGN_OR_RETURN(auto j, ReadJsonFile(f.string()));
      ATENA_RETURN_IF_ERROR(idx.AddViewpoint(scan, vp, j, f.string()));
    }
    return idx;
  }
  if (!fs::exists(path, ec)) return Status::NotFound(path + ": no such file or directory (object boxes)");
  ATENA_ASSIGN_OR_RETURN(auto j, ReadJsonFile(path));
  if (!j.is_object()) return Status::Corruption(path + ": expected an object keyed \"<scan>_<viewpoint>\"");
  for (const auto& [key, rec] : j.items()) {
    std::string scan, vp;
    if (!SplitKey(key, &scan, &vp))
      return Status::Corruption(path + ": key '" + key + "' is not <scan>_<viewpoint>");
    if (!WantScan(scans, scan)) continue;
    ATENA_RETURN_IF_ERROR(idx.AddViewpoint(scan, vp, rec, path));
  }
  return idx;
}

const std::vector<ObjectView>& ObjectIndex::objects_at(const std::string& scan, const std::string& vp) const {
  auto it = at_.find(Key(scan, vp));
  return it == at_.end() ? kNoObjects : it->second;
}

const std::vector<std::string>& ObjectIndex::goal_viewpoints(const std::string& scan, int obj_id) const {
  auto it = goals_.find(GoalKey(scan, obj_id));
  return it == goals_.end() ? kNoViewpoints : it->second;
}

std::vector<std::string> ObjectIndex::names() const {
  std::vector<std::string> out;
  for (const auto& [key, objs] : at_)
    for (const auto& o : objs) out.push_back(o.name);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

nlohmann::json ObjectIndex::ViewpointToJson(const std::string& vp, const std::vector<ObjectView>& objs) {
  nlohmann::json inner = nlohmann::json::object();
  for (const auto& o : objs) {
    nlohmann::json rec;
    rec["name"] = o.name;
    rec["visible_pos"] = o.visible_pos;
    nlohmann::json boxes = nlohmann::json::array();
    for (const auto& b : o.bbox2d) boxes.push_back({b[0], b[1], b[2], b[3]});
    rec["bbox2d"] = boxes;
    inner[std::to_string(o.obj_id)] = rec;
  }
  nlohmann::json out;
  out[vp] = inner;
  return out;
}

}  // namespace atena
