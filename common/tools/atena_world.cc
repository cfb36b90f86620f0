// atena-world: writes the embedded synthetic VLN world (houses, R2R and REVERIE episodes, object
// boxes) in the real dataset formats, deterministically for a seed.
// Exit codes: 0 written, 1 generation or write failure (message on stderr), 2 bad usage
// (common/app/exit_codes.h).
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/world/dataset_writer.h"
#include "common/world/world_generator.h"
#include "common/world/world_options.h"
#include "common/world/world_stats.h"

namespace {

void PrintSummary(const atena::world::World& w, const std::string& out, double seconds) {
  const atena::world::WorldStats s = atena::world::ComputeStats(w);
  auto group = [](const char* name, const atena::world::HouseGroupStats& g) {
    std::printf(
        "%-13s %3d houses, %5d viewpoints, %5lld edges (mean %.2f m), %5d objects (%d atypical), "
        "%zu room types, %zu categories\n",
        name, g.houses, g.viewpoints, static_cast<long long>(g.edges), g.mean_edge_m, g.objects,
        g.atypical_objects, g.room_types.size(), g.categories.size());
  };
  std::printf("atena-world: wrote %s in %.2f s (seed %llu, shift severity %d: %s)\n", out.c_str(), seconds,
              static_cast<unsigned long long>(w.options.seed), w.options.shift.severity,
              atena::world::ShiftKnobNames(w.options.shift).c_str());
  group("train houses", s.train_houses);
  group("unseen houses", s.unseen_houses);
  for (const char* split : atena::world::kSplitNames) {
    const auto& ss = s.splits.at(split);
    std::printf(
        "%-13s R2R %5d paths / %5d instructions, REVERIE %5d paths / %5d instructions, "
        "unseen-synonym rate %.3f\n",
        split, ss.r2r_paths, ss.r2r_instructions, ss.reverie_paths, ss.reverie_instructions,
        ss.unseen_synonym_rate);
  }
}

}  // namespace

int main(int argc, char** argv) {
  namespace aw = atena::world;
  CLI::App app{
      "Write a deterministic synthetic VLN world in the Matterport3D / R2R / REVERIE file formats:\n"
      "  DIR/connectivity/<scan>_connectivity.json, DIR/connectivity/scans.txt,\n"
      "  DIR/R2R_{train,val_seen,val_unseen}.json, DIR/REVERIE_{train,val_seen,val_unseen}.json,\n"
      "  DIR/BBox/<scan>_<vp>.json, DIR/features/views.h5 (per-view image features, 36 x D per\n"
      "  viewpoint, HDF5 as VLN code writes them), DIR/meta/ (manifest and ground truth, synthetic only)."};
  app.footer(aw::ShiftKnobHelp());
  aw::WorldOptions o;
  std::string out;
  std::string shifts = "all";
  bool overwrite = false, no_meta = false, quiet = false;
  int threads = 0;
  app.add_option("--out", out, "Output directory (created when missing)")->required();
  app.add_option("--seed", o.seed, "Seed; the same seed gives byte-identical files")->capture_default_str();
  app.add_option("--train-houses", o.train_houses, "Houses of train and val_seen")->capture_default_str();
  app.add_option("--unseen-houses", o.unseen_houses, "Houses of val_unseen")->capture_default_str();
  app.add_option("--r2r-train", o.r2r.train, "R2R paths per train house in train")->capture_default_str();
  app.add_option("--r2r-val-seen", o.r2r.val_seen, "R2R paths per train house in val_seen")
      ->capture_default_str();
  app.add_option("--r2r-val-unseen", o.r2r.val_unseen, "R2R paths per unseen house")->capture_default_str();
  app.add_option("--reverie-train", o.reverie.train, "REVERIE paths per train house in train")
      ->capture_default_str();
  app.add_option("--reverie-val-seen", o.reverie.val_seen, "REVERIE paths per train house in val_seen")
      ->capture_default_str();
  app.add_option("--reverie-val-unseen", o.reverie.val_unseen, "REVERIE paths per unseen house")
      ->capture_default_str();
  app.add_option("--shift-severity", o.shift.severity, "Shift severity of val_unseen, 0 (none) to 5")
      ->capture_default_str();
  app.add_option("--shifts", shifts,
                 "Shift knobs: all, none, or a comma list of cooccurrence,synonyms,layout,detector,camera")
      ->capture_default_str();
  app.add_option("--feature-dim", o.feature_dim,
                 "D of the per-view image features in features/views.h5 (0: no feature file)")
      ->capture_default_str();
  app.add_option("--threads", threads, "Worker threads (0 = all cores); output does not depend on it")
      ->capture_default_str();
  app.add_flag("--overwrite", overwrite, "Replace a dataset already in --out (only its dataset entries)");
  app.add_flag("--no-meta", no_meta, "Do not write DIR/meta/");
  app.add_flag("--quiet", quiet, "Print nothing on success");
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  o.write_meta = !no_meta;
  if (auto st = aw::ParseShiftKnobs(shifts, &o.shift); !st.ok()) {
    std::cerr << "atena-world: " << st.message() << "\n";
    return atena::app::kExitUsage;
  }
  if (auto st = aw::Validate(o); !st.ok()) {
    std::cerr << "atena-world: " << st.message() << "\n";
    return atena::app::kExitUsage;
  }
  if (threads < 0) {
    std::cerr << "atena-world: --threads must be >= 0, got " << threads << "\n";
    return atena::app::kExitUsage;
  }

  if (auto st = aw::CheckOutputDir(out, overwrite); !st.ok()) {
    std::cerr << "atena-world: " << st.message() << "\n";
    return atena::app::kExitRuntime;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto world = aw::GenerateWorld(o, threads);
  if (!world.ok()) {
    std::cerr << "atena-world: " << world.message() << "\n";
    return atena::app::kExitRuntime;
  }
  if (auto st = aw::WriteWorld(*world, out, overwrite); !st.ok()) {
    std::cerr << "atena-world: " << st.message() << "\n";
    return atena::app::kExitRuntime;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!quiet) PrintSummary(*world, out, seconds);
  return atena::app::kExitOk;
}
