// Writes a generated world in the real dataset formats (GUIDE §4):
//   DIR/connectivity/<scan>_connectivity.json, DIR/connectivity/scans.txt,
//   DIR/R2R_<split>.json, DIR/REVERIE_<split>.json, DIR/BBox/<scan>_<vp>.json,
//   DIR/features/views.h5 (per-view image features, unless feature_dim is 0)
// plus, unless disabled, DIR/meta/ (manifest.json with the options, knob strengths and counts;
// <scan>.json with the ground truth — rooms, viewpoint rooms, objects — which real data lacks).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/core/status.h"
#include "common/world/world_generator.h"

namespace atena::world {

// Creates `dir` when missing. A directory already holding a dataset (connectivity/, BBox/, meta/
// or R2R_/REVERIE_ files) is refused unless `overwrite`, which first removes exactly those entries.
Status WriteWorld(const World& w, const std::string& dir, bool overwrite);
// The checks of WriteWorld without removing anything (creates `dir` when missing), so a tool can
// fail before spending time on generation.
Status CheckOutputDir(const std::string& dir, bool overwrite);

// One connectivity file: [{image_id, pose[16], included, visible[N], unobstructed[N], height}].
nlohmann::json ConnectivityJson(const House& h);
nlohmann::json HouseMetaJson(const GeneratedHouse& g);
nlohmann::json ManifestJson(const World& w);

}  // namespace atena::world
