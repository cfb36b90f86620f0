// atena-pretrain: imitation pre-training of the navigation policy on the embedded world or on
// real R2R/REVERIE data; keeps the checkpoint with the best validation (val_seen) SR.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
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
  std::vector<std::string> report_files;
  int epochs = 8, dim = 128, heads = 4, ffn = 256, layers = 1, visual_dim = 32, min_count = 2, holdout = 0;
  int val_episodes = 0;
  atena::PretrainOptions opt;
  app.add_option("--world", world,
                 "Embedded-world directory written by atena-world (train/val_seen/val_unseen)");
  app.add_option("--connectivity", connectivity, "Real data: connectivity directory");
  app.add_option("--train", train_file, "Real data: training episode file");
  app.add_option("--val", val_file,
                 "Real data: validation episode file (val_seen) that picks the best epoch");
  app.add_option("--bbox", bbox, "Real data: REVERIE BBox directory or BBoxes.json");
  app.add_option("--holdout-scans", holdout,
                 "Hold out this many train scans as an unseen split (never trained on)")
      ->capture_default_str();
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
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  if (dim % heads != 0)
    return Usage("--heads " + std::to_string(heads) + " does not divide --dim " + std::to_string(dim));

  auto task = atena::ParseTask(task_name);
  if (!task.ok()) return Usage("--task: " + task.message());
  atena::DatasetSpec spec;
  std::string val_split = "val_seen";
  if (!world.empty()) {
    spec = atena::WorldSpec(world, *task, {"train", "val_seen", "val_unseen"});
  } else {
    if (connectivity.empty() || train_file.empty() || val_file.empty())
      return Usage("give --world DIR, or --connectivity, --train and --val for real data");
    spec.task = *task;
    spec.connectivity_dir = connectivity;
    spec.split_files = {{"train", train_file}, {"val_seen", val_file}};
    spec.bbox = bbox;
  }
  spec.holdout_scans = holdout;
  spec.holdout_seed = opt.seed;
  auto ds = atena::LoadDataset(spec);
  if (!ds.ok()) return Fail(ds.status());
  const atena::EpisodeSet& train = *ds->split("train");
  std::vector<std::string> texts;
  for (const auto& e : train.episodes) texts.push_back(e.instruction);
  atena::Tokenizer tok = atena::Tokenizer::Build(texts, min_count);
  atena::ObservationEncoder enc(ds->objects_or_null(), visual_dim);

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
  double best_sr = -1;
  nlohmann::json log = nlohmann::json::array();
  for (int e = 0; e < epochs; ++e) {
    atena::ProgressBar bar("epoch " + std::to_string(e + 1) + "/" + std::to_string(epochs));
    auto st = trainer.RunEpoch(e, [&](int done, int total) { bar.Update(done, total); });
    bar.Finish();
    nlohmann::json row = {{"epoch", e + 1},
                          {"loss", st.loss},
                          {"teacher_prob", st.teacher_prob},
                          {"train_seconds", st.seconds}};
    std::string line;
    for (const auto& [name, set] : ds->splits) {
      if (name == "train") continue;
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
