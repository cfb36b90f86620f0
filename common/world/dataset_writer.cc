#include "common/world/dataset_writer.h"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "common/core/json_file.h"
#include "common/data/view_features.h"
#include "common/data/view_features_hdf5.h"
#include "common/world/object_catalog.h"
#include "common/world/view_feature_synth.h"
#include "common/world/visibility.h"
#include "common/world/world_stats.h"

namespace atena::world {

namespace fs = std::filesystem;

namespace {

bool IsDatasetEntry(const std::string& name) {
  auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
  auto json = name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0;
  return name == "connectivity" || name == "BBox" || name == "meta" || name == "features" ||
         (json && (starts("R2R_") || starts("REVERIE_")));
}

Status PrepareDir(const std::string& dir, bool overwrite, bool meta, bool features, bool dry_run) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    return Status::FailedPrecondition("output " + dir + " exists and is not a directory");
  fs::create_directories(dir, ec);
  if (ec) return Status::IoError("cannot create output directory " + dir + ": " + ec.message());
  std::vector<fs::path> existing;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (IsDatasetEntry(e.path().filename().string())) existing.push_back(e.path());
  if (ec) return Status::IoError("cannot list output directory " + dir + ": " + ec.message());
  std::sort(existing.begin(), existing.end());
  if (!existing.empty()) {
    if (!overwrite)
      return Status::AlreadyExists("output directory " + dir + " already holds a dataset (" +
                                   existing.front().filename().string() +
                                   "); pass --overwrite to replace it");
    if (dry_run) return Status::Ok();
    for (const auto& p : existing) {
      fs::remove_all(p, ec);
      if (ec) return Status::IoError("cannot remove " + p.string() + ": " + ec.message());
    }
  }
  if (dry_run) return Status::Ok();
  std::vector<std::string> subdirs = {"connectivity", "BBox"};
  if (meta) subdirs.push_back("meta");
  if (features) subdirs.push_back("features");
  for (const auto& sub : subdirs) {
    fs::create_directories(fs::path(dir) / sub, ec);
    if (ec) return Status::IoError("cannot create " + (fs::path(dir) / sub).string() + ": " + ec.message());
  }
  return Status::Ok();
}

}  // namespace

Status CheckOutputDir(const std::string& dir, bool overwrite) {
  return PrepareDir(dir, overwrite, /*meta=*/false, /*features=*/false, /*dry_run=*/true);
}

nlohmann::json ConnectivityJson(const House& h) {
  const size_t n = h.vps.size();
  std::vector<std::vector<bool>> unobstructed(n, std::vector<bool>(n, false));
  for (auto [a, b] : h.edges) unobstructed[a][b] = unobstructed[b][a] = true;
  const std::vector<std::vector<bool>> visible = ComputeViewpointVisibility(h);
  nlohmann::json out = nlohmann::json::array();
  for (size_t i = 0; i < n; ++i) {
    const HouseViewpoint& v = h.vps[i];
    const Eigen::Vector3d& p = v.position;
    nlohmann::json e;
    e["image_id"] = v.image_id;
    // Camera looking along +y (heading 0) with image x to +x and image y down (-z); row-major
    // with the translation at indices 3, 7 and 11.
    e["pose"] = nlohmann::json::array({1, 0, 0, p.x(), 0, 0, 1, p.y(), 0, -1, 0, p.z(), 0, 0, 0, 1});
    e["included"] = v.included;
    e["visible"] = visible[i];
    e["unobstructed"] = unobstructed[i];
    e["height"] = v.camera_height;
    out.push_back(std::move(e));
  }
  return out;
}

nlohmann::json HouseMetaJson(const GeneratedHouse& g) {
  const House& h = g.house;
  nlohmann::json rooms = nlohmann::json::array();
  for (size_t r = 0; r < h.rooms.size(); ++r) {
    const Room& room = h.rooms[r];
    rooms.push_back({{"room", r},
                     {"type", RoomInfo(room.type).name},
                     {"level", room.level},
                     {"rect", {room.rect.x0, room.rect.y0, room.rect.x1, room.rect.y1}}});
  }
  nlohmann::json vps = nlohmann::json::object();
  for (const HouseViewpoint& v : h.vps)
    vps[v.image_id] = {{"room", v.room}, {"level", v.level}, {"included", v.included}};
  nlohmann::json objects = nlohmann::json::array();
  for (const HouseObject& o : h.objects) {
    objects.push_back({{"objId", o.obj_id},
                       {"category", ObjectCategories()[o.category].name},
                       {"room", o.room},
                       {"position", {o.centre.x(), o.centre.y(), o.centre.z()}},
                       {"atypical", o.atypical}});
  }
  return {{"scan", h.scan},         {"split", g.unseen ? "val_unseen" : "train"},
          {"levels", h.num_levels}, {"rooms", rooms},
          {"viewpoints", vps},      {"objects", objects}};
}

nlohmann::json ManifestJson(const World& w) {
  const WorldOptions& o = w.options;
  auto counts = [](const EpisodeCounts& c) {
    return nlohmann::json{{"train", c.train}, {"val_seen", c.val_seen}, {"val_unseen", c.val_unseen}};
  };
  auto strengths = [](const ShiftStrengths& s) {
    return nlohmann::json{{"atypical_object_rate", s.atypical_object_rate},
                          {"atypical_target_rate", s.atypical_target_rate},
                          {"unseen_synonym_rate", s.unseen_synonym_rate},
                          {"extra_rooms_per_side", s.extra_rooms_per_side},
                          {"one_floor_prob", s.one_floor_prob},
                          {"three_floor_prob", s.three_floor_prob},
                          {"back_room_prob", s.back_room_prob},
                          {"miss_rate", s.miss_rate},
                          {"mislabel_rate", s.mislabel_rate},
                          {"view_drop_rate", s.view_drop_rate},
                          {"box_jitter_px", s.box_jitter_px},
                          {"false_positives_per_vp", s.false_positives_per_vp},
                          {"feature_noise_sd", s.feature_noise_sd},
                          {"appearance_shift_sd", s.appearance_shift_sd}};
  };
  nlohmann::json scans = {{"train", nlohmann::json::array()}, {"val_unseen", nlohmann::json::array()}};
  for (const GeneratedHouse& g : w.houses) scans[g.unseen ? "val_unseen" : "train"].push_back(g.house.scan);
  return {{"generator", "atena-world"},
          {"format_version", 1},
          {"seed", o.seed},
          {"train_houses", o.train_houses},
          {"unseen_houses", o.unseen_houses},
          {"r2r_paths_per_house", counts(o.r2r)},
          {"reverie_paths_per_house", counts(o.reverie)},
          {"shift", {{"severity", o.shift.severity}, {"knobs", ShiftKnobNames(o.shift)}}},
          {"feature_dim", o.feature_dim},
          {"strengths",
           {{"train", strengths(StrengthsFor(o.shift, false))},
            {"val_unseen", strengths(StrengthsFor(o.shift, true))}}},
          {"scans", scans},
          {"stats", StatsJson(ComputeStats(w))}};
}

Status WriteWorld(const World& w, const std::string& dir, bool overwrite) {
  ATENA_RETURN_IF_ERROR(
      PrepareDir(dir, overwrite, w.options.write_meta, w.options.feature_dim > 0, /*dry_run=*/false));
  const fs::path root(dir);
  std::unique_ptr<Hdf5FeatureWriter> features;
  std::unique_ptr<ViewFeatureSynth> synth;
  if (w.options.feature_dim > 0) {
    auto created =
        Hdf5FeatureWriter::Create((root / "features" / "views.h5").string(), w.options.feature_dim);
    if (!created.ok()) return created.status();
    features = std::move(created).value();
    synth = std::make_unique<ViewFeatureSynth>(w.options, w.options.feature_dim);
  }
  std::vector<std::string> scans;
  for (const GeneratedHouse& g : w.houses) {
    const House& h = g.house;
    scans.push_back(h.scan);
    ATENA_RETURN_IF_ERROR(WriteJsonFile((root / "connectivity" / (h.scan + "_connectivity.json")).string(),
                                        ConnectivityJson(h)));
    for (size_t v = 0; v < h.vps.size(); ++v) {
      if (!h.vps[v].included) continue;
      const std::string& id = h.vps[v].image_id;
      ATENA_RETURN_IF_ERROR(WriteJsonFile((root / "BBox" / (h.scan + "_" + id + ".json")).string(),
                                          ObjectIndex::ViewpointToJson(id, g.annotations[v]), 2));
    }
    if (w.options.write_meta)
      ATENA_RETURN_IF_ERROR(
          WriteJsonFile((root / "meta" / (h.scan + ".json")).string(), HouseMetaJson(g), 1));
    if (features)
      for (const ViewFeatureRecord& r : synth->ForHouse(g)) ATENA_RETURN_IF_ERROR(features->Add(r));
  }
  if (features) ATENA_RETURN_IF_ERROR(features->Finish());
  std::sort(scans.begin(), scans.end());
  std::string list;
  for (const auto& s : scans) list += s + "\n";
  ATENA_RETURN_IF_ERROR(
      WriteFileAtomically((root / "connectivity" / "scans.txt").string(), list, /*durable=*/false));
  for (const char* split : kSplitNames) {
    ATENA_RETURN_IF_ERROR(WriteJsonFile((root / (std::string("R2R_") + split + ".json")).string(),
                                        EpisodesToJson(w.r2r.at(split), Task::kR2R), 2));
    ATENA_RETURN_IF_ERROR(WriteJsonFile((root / (std::string("REVERIE_") + split + ".json")).string(),
                                        EpisodesToJson(w.reverie.at(split), Task::kReverie), 2));
  }
  if (w.options.write_meta)
    ATENA_RETURN_IF_ERROR(WriteJsonFile((root / "meta" / "manifest.json").string(), ManifestJson(w), 2));
  return Status::Ok();
}

}  // namespace atena::world
