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

// ---- parse / validate ----

struct Args {
  std::string world, connectivity, train_file, val_file, bbox, out = "policy.ckpt", task_name = "r2r";
  std::vector<std::string> episode_files;
  std::string features, input_name;
  int features_cache_mb = 512;
  int epochs = 8, dim = 128, heads = 4, ffn = 256, layers = 1, visual_dim = 32, min_count = 2, holdout = 0;
  int val_episodes = 0;
  bool use_memory = false;
  int64_t holdout_seed = -1;
  atena::PretrainOptions opt;
};

// Where the episodes come from and what the policy reads.
void AddDataOptions(CLI::App& app, Args* a) {
  app.add_option("--world", a->world,
                 "Embedded-world directory written by atena-world (train/val_seen/val_unseen)");
  app.add_option("--connectivity", a->connectivity, "Real data: connectivity directory");
  app.add_option("--train", a->train_file, "Real data: training episode file");
  app.add_option("--val", a->val_file,
                 "Real data: validation episode file (val_seen) that picks the best epoch");
  app.add_option("--bbox", a->bbox, "Real data: REVERIE BBox directory or BBoxes.json");
  app.add_option("--episodes", a->episode_files,
                 "Episode file(s) by name, FILE or SPLIT=FILE, repeatable (split: the file's name less "
                 "R2R_/REVERIE_); train and val_seen are the ones used")
      ->delimiter(',');
  app.add_option("--features", a->features,
                 "Per-view image features, .h5/.hdf5 or R2R .tsv (36 × D per viewpoint of every scan used)");
  app.add_option("--features-cache-mb", a->features_cache_mb, "Memory for decoded image features, MiB")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--input", a->input_name,
                 "Candidate features: objects | image | image+objects (default: image with --features, "
                 "else objects); recorded in the checkpoint");
  app.add_option("--holdout-scans", a->holdout,
                 "Hold out this many train scans as an unseen split (never trained on)")
      ->capture_default_str();
  app.add_option("--holdout-seed", a->holdout_seed,
                 "Seed choosing the held-out scans (default: --seed); atena-bench holds out with seed 1, so "
                 "policies of other --seed values compared on one held-out set need --holdout-seed 1")
      ->check(CLI::Range(int64_t{0}, std::numeric_limits<int64_t>::max()));
  app.add_option("--task", a->task_name, "r2r | reverie")->capture_default_str();
}

// The model's shape and the training schedule.
void AddTrainingOptions(CLI::App& app, Args* a) {
  atena::PretrainOptions& opt = a->opt;
  app.add_option("--out", a->out, "Checkpoint to write (the best epoch)")->capture_default_str();
  app.add_option("--epochs", a->epochs, "Epochs")->capture_default_str()->check(CLI::Range(1, 1000));
  app.add_option("--dim", a->dim, "Model width D")->capture_default_str()->check(CLI::Range(8, 1024));
  app.add_option("--heads", a->heads, "Attention heads (must divide D)")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  app.add_option("--ffn", a->ffn, "Transformer feed-forward width")
      ->capture_default_str()
      ->check(CLI::Range(8, 8192));
  app.add_option("--layers", a->layers, "Transformer layers")
      ->capture_default_str()
      ->check(CLI::Range(0, 12));
  app.add_option("--visual-dim", a->visual_dim, "Frozen object-embedding width")
      ->capture_default_str()
      ->check(CLI::Range(2, 512));
  app.add_option("--min-count", a->min_count, "Vocabulary minimum word count")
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
  app.add_option("--val-episodes", a->val_episodes, "Validate on the first N episodes only (0 = all)")
      ->capture_default_str();
  app.add_flag("--memory", a->use_memory,
               "Train a policy that reads the house memory: each epoch streams one instruction per path "
               "and every episode navigates with its building's memory of the policy's own earlier greedy "
               "paths; validation runs each building's first instructions with the memory carried over");
}

// What the flags ask for, checked: the task, the candidate input and the dataset.
struct Setup {
  atena::Task task = atena::Task::kR2R;
  atena::CandidateInput input{};
  atena::DatasetSpec spec;
};

atena::Result<atena::DatasetSpec> SpecOf(const Args& a, atena::Task task) {
  atena::DatasetSpec spec;
  if (!a.world.empty()) {
    if (!a.connectivity.empty())
      return atena::Status::InvalidArgument("give --world DIR or --connectivity, not both");
    // The world's own files, less those a named file replaces.
    std::vector<std::string> own = {"train", "val_seen", "val_unseen"};
    for (const auto& e : a.episode_files) {
      const auto [label, file] = atena::SplitLabel(e);
      const std::string name = label.empty() ? atena::SplitNameOfFile(file) : label;
      own.erase(std::remove(own.begin(), own.end(), name), own.end());
    }
    spec = atena::WorldSpec(a.world, task, own);
  } else {
    if (a.connectivity.empty())
      return atena::Status::InvalidArgument(
          "give --world DIR, or --connectivity with --train/--val or --episodes");
    spec.task = task;
    spec.connectivity_dir = a.connectivity;
    if (!a.train_file.empty()) spec.split_files["train"] = a.train_file;
    if (!a.val_file.empty()) spec.split_files["val_seen"] = a.val_file;
    spec.bbox = a.bbox;
  }
  ATENA_RETURN_IF_ERROR(atena::AddEpisodeFiles(a.episode_files, &spec));
  if (spec.split_files.count("train") == 0 || spec.split_files.count("val_seen") == 0)
    return atena::Status::InvalidArgument(
        "pre-training needs a train and a val_seen split: give --train and --val, or name them "
        "with --episodes (e.g. R2R_train.json,R2R_val_seen.json)");
  spec.features = a.features;
  spec.features_cache_bytes = static_cast<size_t>(a.features_cache_mb) << 20;
  spec.holdout_scans = a.holdout;
  spec.holdout_seed = a.holdout_seed >= 0 ? static_cast<uint64_t>(a.holdout_seed) : a.opt.seed;
  return spec;
}

// `input_name` gets its default (image with --features, else objects).
atena::Result<Setup> Validate(Args* a) {
  if (a->dim % a->heads != 0)
    return atena::Status::InvalidArgument("--heads " + std::to_string(a->heads) + " does not divide --dim " +
                                          std::to_string(a->dim));
  Setup s;
  auto task = atena::ParseTask(a->task_name);
  if (!task.ok()) return atena::Status::InvalidArgument("--task: " + task.message());
  s.task = *task;
  if (a->input_name.empty()) a->input_name = a->features.empty() ? "objects" : "image";
  const auto input = atena::ParseCandidateInput(a->input_name);
  if (!input)
    return atena::Status::InvalidArgument("--input '" + a->input_name +
                                          "': expected objects, image or image+objects");
  if (atena::UsesImage(*input) && a->features.empty())
    return atena::Status::InvalidArgument("--input " + a->input_name +
                                          " needs the image features: give --features FILE");
  if (!atena::UsesImage(*input) && !a->features.empty())
    return atena::Status::InvalidArgument(
        "--features is given but --input is objects: use --input image or image+objects");
  s.input = *input;
  ATENA_ASSIGN_OR_RETURN(s.spec, SpecOf(*a, s.task));
  return s;
}

// ---- load: the data, the vocabulary, the encoder and the fresh policy ----

struct Model {
  atena::Dataset ds;
  atena::Tokenizer tok;
  std::unique_ptr<atena::ObservationEncoder> enc;
  std::unique_ptr<atena::model::Policy<float>> policy;
};

atena::Result<std::unique_ptr<Model>> Load(const Args& a, const Setup& s) {
  auto m = std::make_unique<Model>();
  ATENA_ASSIGN_OR_RETURN(m->ds, atena::LoadDataset(s.spec));
  const atena::EpisodeSet& train = *m->ds.split("train");
  std::vector<std::string> texts;
  for (const auto& e : train.episodes) texts.push_back(e.instruction);
  m->tok = atena::Tokenizer::Build(texts, a.min_count);
  m->enc = std::make_unique<atena::ObservationEncoder>(m->ds.objects_or_null(), a.visual_dim, s.input,
                                                       m->ds.features_or_null());
  if (a.use_memory) m->enc->set_memory_version(atena::memory::kMemoryLayoutVersion);
  atena::model::PolicyConfig cfg;
  cfg.dim = a.dim;
  cfg.num_heads = a.heads;
  cfg.ffn_dim = a.ffn;
  cfg.num_layers = a.layers;
  cfg.vocab_size = m->tok.vocab_size();
  cfg.max_tokens = m->tok.max_len();
  cfg.candidate_dim = m->enc->feature_dim();
  cfg.object_dim = s.task == atena::Task::kReverie ? m->enc->object_feature_dim() : 0;
  cfg.seed = a.opt.seed;
  m->policy = std::make_unique<atena::model::Policy<float>>(cfg);
  std::cerr << "atena-pretrain: " << train.episodes.size() << " training episodes, vocabulary "
            << m->tok.vocab_size() << ", " << m->policy->params().NumElements() << " parameters";
  if (!m->ds.holdout.empty()) {
    std::cerr << ", held-out scans (never trained on):";
    for (const auto& h : m->ds.holdout) std::cerr << " " << h;
  }
  std::cerr << "\n";
  return m;
}

// ---- train: the epochs, each validated; the best val_seen SR's checkpoint written ----

struct Training {
  nlohmann::json log = nlohmann::json::array();
  double best_sr = -1;
};

constexpr const char* kValSplit = "val_seen";

// One epoch's validation on every split but train; saves the checkpoint when val_seen's SR is the
// best yet. `line` gets the console's summary.
atena::Status ValidateEpoch(const Args& a, const Setup& s, Model& m, int epoch,
                            const std::map<std::string, atena::EpisodeSet>& val_sets, nlohmann::json* row,
                            std::string* line, Training* t) {
  atena::NavContext ctx{m.enc.get(), &m.tok};
  atena::PolicyEvalOptions eo;
  eo.threads = a.opt.threads;
  eo.max_steps = a.opt.max_steps;
  eo.max_episodes = a.val_episodes;
  eo.persistent_memory = a.use_memory;
  for (const auto& [name, set] : val_sets) {
    ATENA_ASSIGN_OR_RETURN(
        const auto r, atena::EvaluatePolicy(*m.policy, ctx, m.ds.graphs, set, m.ds.objects_or_null(), eo));
    (*row)[name] = {{"sr", r.mean.sr}, {"spl", r.mean.spl}, {"ne", r.mean.ne}, {"count", r.count}};
    char buf[160];
    std::snprintf(buf, sizeof buf, "  %s SR %.1f SPL %.1f", name.c_str(), r.mean.sr, r.mean.spl);
    *line += buf;
    if (name != kValSplit || r.mean.sr <= t->best_sr) continue;
    t->best_sr = r.mean.sr;
    atena::CheckpointMeta meta;
    meta.visual_dim = a.visual_dim;
    meta.input = s.input;
    meta.image_dim = m.enc->image_dim();
    meta.memory_version = m.enc->memory_layout().version;
    meta.task = a.task_name;
    meta.notes = "epoch " + std::to_string(epoch + 1) + ", " + kValSplit + " SR " + std::to_string(r.mean.sr);
    ATENA_RETURN_IF_ERROR(atena::SaveCheckpoint(a.out, *m.policy, m.tok, meta));
    (*row)["saved"] = true;
  }
  return atena::Status::Ok();
}

atena::Result<Training> Train(const Args& a, const Setup& s, Model& m) {
  atena::NavContext ctx{m.enc.get(), &m.tok};
  atena::PretrainOptions opt = a.opt;
  opt.memory = a.use_memory;
  atena::Pretrainer trainer(m.policy.get(), ctx, &m.ds.graphs, m.ds.split("train"), m.ds.objects_or_null(),
                            opt, a.epochs);
  // With a memory, validation streams each path's first instruction only: later instructions of a
  // path would find the path itself remembered.
  std::map<std::string, atena::EpisodeSet> val_sets;
  for (const auto& [name, set] : m.ds.splits)
    if (name != "train") val_sets[name] = a.use_memory ? atena::FirstInstructionPerPath(set) : set;
  Training t;
  for (int e = 0; e < a.epochs; ++e) {
    atena::ProgressBar bar("epoch " + std::to_string(e + 1) + "/" + std::to_string(a.epochs));
    auto epoch_stats = trainer.RunEpoch(e, [&](int done, int total) { bar.Update(done, total); });
    bar.Finish();
    if (!epoch_stats.ok()) return epoch_stats.status();
    const atena::EpochStats& st = *epoch_stats;
    nlohmann::json row = {{"epoch", e + 1},
                          {"loss", st.loss},
                          {"teacher_prob", st.teacher_prob},
                          {"train_seconds", st.seconds}};
    std::string line;
    ATENA_RETURN_IF_ERROR(ValidateEpoch(a, s, m, e, val_sets, &row, &line, &t));
    t.log.push_back(row);
    std::fprintf(stderr, "epoch %d loss %.4f teacher %.2f (%.1fs)%s\n", e + 1, st.loss, st.teacher_prob,
                 st.seconds, line.c_str());
  }
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pre-train the ATENA navigation policy by imitation (teacher + student forcing)"};
  Args a;
  AddDataOptions(app, &a);
  AddTrainingOptions(app, &a);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  auto setup = Validate(&a);
  if (!setup.ok()) return Fail(setup.status());
  auto model = Load(a, *setup);
  if (!model.ok()) return Fail(model.status());
  auto trained = Train(a, *setup, **model);
  if (!trained.ok()) return Fail(trained.status());
  std::cout << trained->log.dump(2) << "\n";
  std::cerr << "atena-pretrain: best " << kValSplit << " SR " << trained->best_sr << ", checkpoint " << a.out
            << "\n";
  return atena::app::kExitOk;
}
