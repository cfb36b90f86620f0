// atena-pretrain: imitation pre-training of the navigation policy on the embedded world or on
// real R2R/REVERIE data; keeps the checkpoint with the best validation (val_seen) SR.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/core/label.h"
#include "common/nav/dataset.h"
#include "common/nav/policy_eval.h"
#include "common/nav/pretrain.h"
#include "common/nav/progress.h"

namespace {

int Fail(const atena::Status& s) { return atena::app::Fail("atena-pretrain", s); }
int Usage(const std::string& m) { return Fail(atena::Status::InvalidArgument(m)); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pre-train the ATENA navigation policy by imitation (teacher + student forcing)"};
  std::string world, connectivity, train_file, val_file, bbox, out = "policy.ckpt", task_name = "r2r";
  std::vector<std::string> report_files, episode_files;
  std::string features, input_name;
  int features_cache_mb = 512;
  int epochs = 8, dim = 128, heads = 4, ffn = 256, layers = 1, visual_dim = 32, min_count = 2, holdout = 0;
  int val_episodes = 0;
  bool use_memory = false;
  int64_t holdout_seed = -1;
  atena::PretrainOptions opt;
  app.add_option("--world", world,
                 "Embedded-world directory written by atena-world (train/val_seen/val_unseen)");
  app.add_option("--connectivity", connectivity, "Real data: connectivity directory");
  app.add_option("--train", train_file, "Real data: training episode file");
  app.add_option("--val", val_file,
                 "Real data: validation episode file (val_seen) that picks the best epoch");
  app.add_option("--bbox", bbox, "Real data: REVERIE BBox directory or BBoxes.json");
  app.add_option("--episodes", episode_files,
                 "Episode file(s) by name, FILE or SPLIT=FILE, repeatable (split: the file's name less "
                 "R2R_/REVERIE_); train and val_seen are the ones used")
      ->delimiter(',');
  app.add_option("--features", features,
                 "Per-view image features, .h5/.hdf5 or R2R .tsv (36 × D per viewpoint of every scan used)");
  app.add_option("--features-cache-mb", features_cache_mb, "Memory for decoded image features, MiB")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--input", input_name,
                 "Candidate features: objects | image | image+objects (default: image with --features, "
                 "else objects); recorded in the checkpoint");
  app.add_option("--holdout-scans", holdout,
                 "Hold out this many train scans as an unseen split (never trained on)")
      ->capture_default_str();
  app.add_option("--holdout-seed", holdout_seed,
                 "Seed choosing the held-out scans (default: --seed); atena-bench holds out with seed 1, so "
                 "policies of other --seed values compared on one held-out set need --holdout-seed 1")
      ->check(CLI::Range(int64_t{0}, std::numeric_limits<int64_t>::max()));
  app.add_option("--task", task_name, "r2r | reverie")->capture_default_str();
  app.add_option("--out", out, "Checkpoint to write (the best epoch)")->capture_default_str();
  app.add_option("--epochs", epochs, "Epochs")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--dim", dim, "Model width D")->capture_default_str()->check(CLI::Range(8, 1024));
  app.add_option("--heads", heads, "Attention heads (must divide D)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  app.add_option("--ffn", ffn, "Transformer feed-forward width")
      ->capture_default_str()
      ->check(CLI::Range(8, 8192));
  app.add_option("--layers", layers, "Transformer layers")->capture_default_str()->check(CLI::Range(0, 12));
  app.add_option("--visual-dim", visual_dim, "Frozen object-embedding width")
      ->capture_default_str()
      ->check(CLI::Range(2, 512));
  app.add_option("--min-count", min_count, "Vocabulary minimum word count")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--batch", opt.batch_size, "Episodes per update")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--lr", opt.lr, "Peak learning rate")->capture_default_str()->check(CLI::Range(1e-7, 1.0));
  app.add_option("--teacher-start", opt.teacher_prob_start, "Teacher-forcing probability, first epoch")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--teacher-end", opt.teacher_prob_end, "Teacher-forcing probability, last epoch")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--threads", opt.threads, "Worker threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--seed", opt.seed, "Seed (initialisation, order, sampling)")->capture_default_str();
  app.add_option("--val-episodes", val_episodes, "Validate on the first N episodes only (0 = all)")
      ->capture_default_str();
  app.add_flag("--memory", use_memory,
               "Train a policy that reads the house memory: each epoch streams one instruction per path "
               "and every episode navigates with its building's memory of the policy's own earlier greedy "
               "paths; validation runs each building's first instructions with the memory carried over");
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  if (dim % heads != 0)
    return Usage("--heads " + std::to_string(heads) + " does not divide --dim " + std::to_string(dim));

  auto task = atena::ParseTask(task_name);
  if (!task.ok()) return Usage("--task: " + task.message());
  if (input_name.empty()) input_name = features.empty() ? "objects" : "image";
  const auto input = atena::ParseCandidateInput(input_name);
  if (!input) return Usage("--input '" + input_name + "': expected objects, image or image+objects");
  if (atena::UsesImage(*input) && features.empty())
    return Usage("--input " + input_name + " needs the image features: give --features FILE");
  if (!atena::UsesImage(*input) && !features.empty())
    return Usage("--features is given but --input is objects: use --input image or image+objects");
  atena::DatasetSpec spec;
  std::string val_split = "val_seen";
  if (!world.empty()) {
    if (!connectivity.empty()) return Usage("give --world DIR or --connectivity, not both");
    // The world's own files, less those a named file replaces.
    std::vector<std::string> own = {"train", "val_seen", "val_unseen"};
    for (const auto& e : episode_files) {
      const auto [label, file] = atena::SplitLabel(e);
      const std::string name = label.empty() ? atena::SplitNameOfFile(file) : label;
      own.erase(std::remove(own.begin(), own.end(), name), own.end());
    }
    spec = atena::WorldSpec(world, *task, own);
  } else {
    if (connectivity.empty())
      return Usage("give --world DIR, or --connectivity with --train/--val or --episodes");
    spec.task = *task;
    spec.connectivity_dir = connectivity;
    if (!train_file.empty()) spec.split_files["train"] = train_file;
    if (!val_file.empty()) spec.split_files["val_seen"] = val_file;
    spec.bbox = bbox;
  }
  if (auto st = atena::AddEpisodeFiles(episode_files, &spec); !st.ok()) return Fail(st);
  if (spec.split_files.count("train") == 0 || spec.split_files.count("val_seen") == 0)
    return Usage(
        "pre-training needs a train and a val_seen split: give --train and --val, or name them "
        "with --episodes (e.g. R2R_train.json,R2R_val_seen.json)");
  spec.features = features;
  spec.features_cache_bytes = static_cast<size_t>(features_cache_mb) << 20;
  spec.holdout_scans = holdout;
  spec.holdout_seed = holdout_seed >= 0 ? static_cast<uint64_t>(holdout_seed) : opt.seed;
  auto ds = atena::LoadDataset(spec);
  if (!ds.ok()) return Fail(ds.status());
  const atena::EpisodeSet& train = *ds->split("train");
  std::vector<std::string> texts;
  for (const auto& e : train.episodes) texts.push_back(e.instruction);
  atena::Tokenizer tok = atena::Tokenizer::Build(texts, min_count);
  atena::ObservationEncoder enc(ds->objects_or_null(), visual_dim, *input, ds->features_or_null());
  if (use_memory) enc.set_memory_version(atena::memory::kMemoryLayoutVersion);
  opt.memory = use_memory;

  atena::model::PolicyConfig cfg;
  cfg.dim = dim;
  cfg.num_heads = heads;
  cfg.ffn_dim = ffn;
  cfg.num_layers = layers;
  cfg.vocab_size = tok.vocab_size();
  cfg.max_tokens = tok.max_len();
  cfg.candidate_dim = enc.feature_dim();
  cfg.object_dim = *task == atena::Task::kReverie ? enc.object_feature_dim() : 0;
  cfg.seed = opt.seed;
  atena::model::Policy<float> policy(cfg);
  std::cerr << "atena-pretrain: " << train.episodes.size() << " training episodes, vocabulary "
            << tok.vocab_size() << ", " << policy.params().NumElements() << " parameters";
  if (!ds->holdout.empty()) {
    std::cerr << ", held-out scans (never trained on):";
    for (const auto& s : ds->holdout) std::cerr << " " << s;
  }
  std::cerr << "\n";

  atena::NavContext ctx{&enc, &tok};
  atena::Pretrainer trainer(&policy, ctx, &ds->graphs, &train, ds->objects_or_null(), opt, epochs);
  atena::PolicyEvalOptions eo;
  eo.threads = opt.threads;
  eo.max_steps = opt.max_steps;
  eo.max_episodes = val_episodes;
  eo.persistent_memory = use_memory;
  // With a memory, validation streams each path's first instruction only: later instructions of a
  // path would find the path itself remembered.
  std::map<std::string, atena::EpisodeSet> val_sets;
  for (const auto& [name, set] : ds->splits)
    if (name != "train") val_sets[name] = use_memory ? atena::FirstInstructionPerPath(set) : set;
  double best_sr = -1;
  nlohmann::json log = nlohmann::json::array();
  for (int e = 0; e < epochs; ++e) {
    atena::ProgressBar bar("epoch " + std::to_string(e + 1) + "/" + std::to_string(epochs));
    auto epoch_stats = trainer.RunEpoch(e, [&](int done, int total) { bar.Update(done, total); });
    bar.Finish();
    if (!epoch_stats.ok()) return Fail(epoch_stats.status());
    const atena::EpochStats& st = *epoch_stats;
    nlohmann::json row = {{"epoch", e + 1},
                          {"loss", st.loss},
                          {"teacher_prob", st.teacher_prob},
                          {"train_seconds", st.seconds}};
    std::string line;
    for (const auto& [name, set] : val_sets) {
      auto r = atena::EvaluatePolicy(policy, ctx, ds->graphs, set, ds->objects_or_null(), eo);
      if (!r.ok()) return Fail(r.status());
      row[name] = {{"sr", r->mean.sr}, {"spl", r->mean.spl}, {"ne", r->mean.ne}, {"count", r->count}};
      char buf[160];
      std::snprintf(buf, sizeof buf, "  %s SR %.1f SPL %.1f", name.c_str(), r->mean.sr, r->mean.spl);
      line += buf;
      if (name == val_split && r->mean.sr > best_sr) {
        best_sr = r->mean.sr;
        atena::CheckpointMeta meta;
        meta.visual_dim = visual_dim;
        meta.input = *input;
        meta.image_dim = enc.image_dim();
        meta.memory_version = enc.memory_layout().version;
        meta.task = task_name;
        meta.notes =
            "epoch " + std::to_string(e + 1) + ", " + val_split + " SR " + std::to_string(r->mean.sr);
        auto saved = atena::SaveCheckpoint(out, policy, tok, meta);
        if (!saved.ok()) return Fail(saved);
        row["saved"] = true;
      }
    }
    log.push_back(row);
    std::fprintf(stderr, "epoch %d loss %.4f teacher %.2f (%.1fs)%s\n", e + 1, st.loss, st.teacher_prob,
                 st.seconds, line.c_str());
  }
  std::cout << log.dump(2) << "\n";
  std::cerr << "atena-pretrain: best " << val_split << " SR " << best_sr << ", checkpoint " << out << "\n";
  return atena::app::kExitOk;
}
