// atena-train-head: trains ATENA's self-prediction head before deployment, on rollouts of the
// pre-trained policy over the training split (greedy, as deployed, plus --sampled-rollouts passes
// with sampled actions for more failures; success by the task's rule, as the oracle answers it),
// picks its epoch on a validation part carved from the training scans' paths, and writes the
// policy again with the head beside it. Reports how well the head knows (accuracy,
// AUC, Brier, ECE, reliability bins, accuracy at confidence margins) on that validation part,
// val_seen and the unseen scans (val_unseen or the held-out ones), next to the fresh random head
// the paper starts from.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "common/adapt/adapter.h"
#include "common/adapt/self_head_train.h"
#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/core/json_file.h"
#include "common/nav/progress.h"
#include "common/nav/self_head_data.h"

namespace {

namespace adapt = atena::adapt;

int Fail(const atena::Status& s) { return atena::app::Fail("atena-train-head", s); }

using atena::config::FlagTable;

// The data flags every tool takes, but --split: this tool rolls out train and scores every other
// split there is.
FlagTable Flags() {
  FlagTable data;
  for (const auto& row : atena::config::DataFlagRows())
    if (row.flag != "--split") data.push_back(row);
  return atena::config::Concat(
      {{{"--checkpoint", "learner.checkpoint", "Pre-trained policy (atena-pretrain); required"}}, data});
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

nlohmann::json MetricsJson(const adapt::HeadMetrics& m) {
  nlohmann::json j = {{"count", m.count},
                      {"positives", m.positives},
                      {"base_rate", m.base_rate},
                      {"predicted_positive_rate", m.predicted_positive_rate},
                      {"accuracy", m.accuracy},
                      {"auc", m.auc},
                      {"brier", m.brier},
                      {"log_loss", m.log_loss},
                      {"ece", m.ece}};
  for (const auto& b : m.bins)
    j["reliability"].push_back({{"lo", b.lo},
                                {"hi", b.hi},
                                {"count", b.count},
                                {"mean_predicted", b.mean_predicted},
                                {"observed", b.observed}});
  for (const auto& a : m.margins)
    j["margins"].push_back(
        {{"margin", a.margin}, {"kept", a.kept}, {"kept_share", a.kept_share}, {"accuracy", a.accuracy}});
  return j;
}

// ---- parse / validate ----

// The tool's own options, beside the configuration's data flags.
struct Options {
  std::string out, report_file, balance_name = "reweight";
  double val_fraction = 0.1;
  int threads = 2, max_episodes = 0, sampled_rollouts = 6;
  adapt::HeadTrainOptions topt;
};

void AddOptions(CLI::App& app, Options* o) {
  app.add_option("--out", o->out, "Checkpoint to write: the same policy with the trained head")->required();
  app.add_option("--report", o->report_file, "Write the training log and every split's metrics as JSON");
  app.add_option("--val-fraction", o->val_fraction,
                 "Share of the training paths held out to pick the epoch (never val_seen/unseen/holdout)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 0.5));
  app.add_option("--epochs", o->topt.max_epochs, "Most epochs")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--patience", o->topt.patience,
                 "Stop after this many epochs without a better validation loss")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--batch", o->topt.batch_size, "Episodes per Adam step")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--lr", o->topt.lr, "Adam learning rate")
      ->capture_default_str()
      ->check(CLI::Range(1e-7, 1.0));
  app.add_option("--weight-decay", o->topt.weight_decay, "AdamW decoupled weight decay")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--balance", o->balance_name,
                 "Class imbalance: reweight (each class half of the loss) or none (the training base rate)")
      ->capture_default_str();
  app.add_option("--sampled-rollouts", o->sampled_rollouts,
                 "Also train on this many rollouts per training episode with actions sampled from the policy")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  app.add_option("--seed", o->topt.seed, "Head initialisation, batch order and the validation carve")
      ->capture_default_str();
  app.add_option("--threads", o->threads, "Rollout threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  app.add_option("--max-episodes", o->max_episodes,
                 "Roll out only the first N episodes of each split (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
}

// What the options cannot say alone: the balance's name, the training options, the files.
atena::Status CheckOptions(const atena::proto::Deployment& cfg, Options* o) {
  auto balance = adapt::ParseClassBalance(o->balance_name);
  if (!balance.ok()) return atena::Status::InvalidArgument("--balance: " + balance.message());
  o->topt.balance = *balance;
  ATENA_RETURN_IF_ERROR(adapt::ValidateHeadTrainOptions(o->topt));
  const std::string& checkpoint = cfg.learner().checkpoint();
  if (checkpoint.empty())
    return atena::Status::InvalidArgument("no checkpoint: give --checkpoint or learner.checkpoint");
  // Fail before minutes of rollouts rather than at the end.
  const auto parent = std::filesystem::absolute(o->out).parent_path();
  if (!std::filesystem::is_directory(parent))
    return atena::Status::InvalidArgument("--out " + o->out + ": directory " + parent.string() +
                                          " does not exist");
  std::error_code e1, e2;
  if (std::filesystem::weakly_canonical(o->out, e1) == std::filesystem::weakly_canonical(checkpoint, e2))
    return atena::Status::InvalidArgument(
        "--out is the input checkpoint: write the policy with its head to another file");
  return atena::Status::Ok();
}

// The data flags' dataset, with every split of a --world (the head trains on train, is scored on
// the others).
atena::Result<atena::DatasetSpec> SpecOf(const atena::proto::Data& d, atena::Task task) {
  ATENA_ASSIGN_OR_RETURN(atena::DatasetSpec spec, atena::config::ToDatasetSpec(d));
  if (!d.world().empty()) {
    atena::DatasetSpec all = atena::WorldSpec(d.world(), task, {"train", "val_seen", "val_unseen"});
    all.holdout_scans = spec.holdout_scans;
    all.features = spec.features;
    all.features_cache_bytes = spec.features_cache_bytes;
    spec = all;
  }
  if (spec.split_files.count("train") == 0)
    return atena::Status::InvalidArgument(
        "the head trains on the train split: give --world DIR or --train FILE");
  return spec;
}

// ---- load ----

struct Inputs {
  atena::LoadedPolicy loaded;
  atena::Dataset ds;
  std::unique_ptr<atena::ObservationEncoder> enc;
  atena::NavContext ctx;
  double load_s = 0;  // loading the data and its encoder
};

atena::Result<std::unique_ptr<Inputs>> Load(const std::string& checkpoint, const atena::DatasetSpec& spec,
                                            atena::Task task) {
  auto in = std::make_unique<Inputs>();
  ATENA_ASSIGN_OR_RETURN(in->loaded, atena::LoadCheckpoint(checkpoint));
  if (in->loaded.meta.task != atena::TaskName(task))
    return atena::Status::InvalidArgument("checkpoint " + checkpoint + " was trained for " +
                                          in->loaded.meta.task + ", --task is " + atena::TaskName(task));
  if (in->loaded.self_head)
    std::cerr << "atena-train-head: " << checkpoint << " already holds a self head; it is replaced\n";
  const auto t_load = std::chrono::steady_clock::now();
  ATENA_ASSIGN_OR_RETURN(in->ds, atena::LoadDataset(spec));
  // A memory policy's rollouts carry each building's memory over (CollectHeadRollouts).
  ATENA_ASSIGN_OR_RETURN(
      in->enc, atena::app::MakeEncoder(in->ds, in->loaded, checkpoint, in->loaded.meta.memory_version != 0));
  in->load_s = Seconds(t_load);
  in->ctx = atena::NavContext{in->enc.get(), &in->loaded.tokenizer};
  return in;
}

// ---- train ----

// One split's rollouts, with a progress bar.
atena::Result<atena::HeadRollouts> Collect(const Inputs& in, const atena::HeadRolloutOptions& ro,
                                           const std::string& split, const std::string& bar_name) {
  atena::ProgressBar bar(bar_name);
  auto r = atena::CollectHeadRollouts(*in.loaded.policy, in.ctx, in.ds.graphs, *in.ds.split(split),
                                      in.ds.objects_or_null(), ro,
                                      [&](int done, int total) { bar.Update(done, total); });
  bar.Finish();
  return r;
}

// The training data: the train split's rollouts, split by path into a fit part and the validation
// part that picks the epoch, and the sampled-action rollouts of the same episodes.
struct TrainingData {
  adapt::HeadData fit, val, stop;
  double rollout_s = 0;
};

atena::Result<TrainingData> GatherTrainingData(const Inputs& in, const atena::HeadRolloutOptions& ro,
                                               const Options& o) {
  TrainingData t;
  const auto t0 = std::chrono::steady_clock::now();
  auto train = Collect(in, ro, "train", "rollouts train");
  if (!train.ok()) return train.status().WithContext("train");
  t.rollout_s = Seconds(t0);
  const std::vector<uint8_t> is_val = adapt::CarveByGroup(train->path_index, o.val_fraction, o.topt.seed);
  std::vector<int> fit_rows, val_rows;
  for (int i = 0; i < train->data.size(); ++i) (is_val[i] ? val_rows : fit_rows).push_back(i);
  if (val_rows.empty() || fit_rows.empty())
    return atena::Status::InvalidArgument("too few training paths to carve a validation part (" +
                                          std::to_string(train->data.size()) + " episodes)");
  t.fit = adapt::SelectRows(train->data, fit_rows);
  t.val = adapt::SelectRows(train->data, val_rows);
  // Extra rollouts with sampled actions: the same policy in more varied and more often failed
  // episodes. They join the fit part, and the stopping set beside the greedy validation episodes
  // (which alone hold only a few failures); train_val's metrics stay the greedy episodes'.
  t.stop = t.val;
  for (int k = 1; k <= o.sampled_rollouts; ++k) {
    atena::HeadRolloutOptions so = ro;
    so.mode = atena::ActionMode::kSample;
    so.seed = o.topt.seed + static_cast<uint64_t>(k);
    ATENA_ASSIGN_OR_RETURN_WITH(auto more, Collect(in, so, "train", "sampled rollouts " + std::to_string(k)),
                                "train (sampled)");
    adapt::AppendRows(&t.fit, adapt::SelectRows(more.data, fit_rows));
    adapt::AppendRows(&t.stop, adapt::SelectRows(more.data, val_rows));
    std::cerr << "atena-train-head: sampled rollouts " << k << ": SR " << more.eval.mean.sr << "\n";
  }
  return t;
}

// ---- score ----

// The trained head and the paper's fresh one on each split: a table on stdout, JSON for the report.
class Scorer {
 public:
  Scorer(const adapt::SelfHead<float>& head, const adapt::SelfHead<float>& fresh)
      : head_(head), fresh_(fresh) {
    std::printf("%-12s %6s %6s %7s %7s %7s %7s %7s | %-22s %-22s %-22s | fresh acc/auc\n", "split", "count",
                "SR%", "acc", "AUC", "Brier", "ECE", "pred+", "acc@0.1 (kept)", "acc@0.2 (kept)",
                "acc@0.3 (kept)");
  }

  atena::Status Score(const std::string& name, const adapt::HeadData& data, double sr) {
    ATENA_ASSIGN_OR_RETURN_WITH(
        auto m, adapt::EvaluateHeadPredictions(adapt::PredictSuccess(head_, data.states), data.success),
        name);
    ATENA_ASSIGN_OR_RETURN_WITH(
        auto f, adapt::EvaluateHeadPredictions(adapt::PredictSuccess(fresh_, data.states), data.success),
        name);
    splits_[name] = MetricsJson(m);
    splits_[name]["policy_sr"] = sr;
    splits_[name]["fresh_head"] = MetricsJson(f);
    std::printf("%-12s %6d %6.1f %7.3f %7.3f %7.3f %7.3f %7.3f |", name.c_str(), m.count, sr, m.accuracy,
                m.auc, m.brier, m.ece, m.predicted_positive_rate);
    for (const auto& a : m.margins) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.3f (%.0f%%)", a.accuracy, 100 * a.kept_share);
      std::printf(" %-22s", buf);
    }
    std::printf("| %.3f/%.3f\n", f.accuracy, f.auc);
    return atena::Status::Ok();
  }
  // The policy's SR on episodes already rolled out (their success column).
  atena::Status Score(const std::string& name, const adapt::HeadData& data) {
    double s = 0;
    for (uint8_t v : data.success) s += v;
    return Score(name, data, 100.0 * s / data.size());
  }
  nlohmann::json& splits() { return splits_; }

 private:
  const adapt::SelfHead<float>& head_;
  const adapt::SelfHead<float>& fresh_;
  nlohmann::json splits_;
};

// Every split but train, rolled out and scored; `seconds` gets each one's rollout time.
atena::Status ScoreOtherSplits(const Inputs& in, const atena::HeadRolloutOptions& ro, Scorer* scorer,
                               nlohmann::json* seconds) {
  for (const auto& [name, set] : in.ds.splits) {
    if (name == "train") continue;
    const auto t0 = std::chrono::steady_clock::now();
    ATENA_ASSIGN_OR_RETURN_WITH(auto r, Collect(in, ro, name, "rollouts " + name), name);
    (*seconds)["rollouts_" + name] = Seconds(t0);
    ATENA_RETURN_IF_ERROR(scorer->Score(name, r.data, r.eval.mean.sr));
  }
  return atena::Status::Ok();
}

// ---- write ----

atena::Status WriteHeadCheckpoint(const Inputs& in, const std::string& out,
                                  const adapt::SelfHead<float>& head, const adapt::HeadTrainReport& trained,
                                  int fit_episodes, double val_auc) {
  atena::CheckpointMeta meta = in.loaded.meta;
  char note[160];
  std::snprintf(note, sizeof note, "self head: %d training episodes, epoch %d, train_val AUC %.3f",
                fit_episodes, trained.best_epoch, val_auc);
  meta.notes += (meta.notes.empty() ? "" : "; ") + std::string(note);
  return atena::SaveCheckpoint(out, *in.loaded.policy, in.loaded.tokenizer, meta, &head.params());
}

nlohmann::json ReportJson(const Options& o, const std::string& checkpoint, atena::Task task, const Inputs& in,
                          const TrainingData& t, const adapt::HeadTrainReport& trained) {
  const adapt::HeadTrainOptions& topt = o.topt;
  nlohmann::json rep;
  rep["checkpoint"] = checkpoint;
  rep["out"] = o.out;
  rep["task"] = atena::TaskName(task);
  rep["holdout_scans"] = in.ds.holdout;
  rep["options"] = {{"max_epochs", topt.max_epochs},
                    {"patience", topt.patience},
                    {"batch_size", topt.batch_size},
                    {"lr", topt.lr},
                    {"weight_decay", topt.weight_decay},
                    {"balance", adapt::ClassBalanceName(topt.balance)},
                    {"seed", topt.seed},
                    {"sampled_rollouts", o.sampled_rollouts},
                    {"val_fraction", o.val_fraction},
                    {"max_episodes", o.max_episodes}};
  rep["training"] = {{"fit_episodes", t.fit.size()},
                     {"val_episodes", t.val.size()},
                     {"stopping_episodes", t.stop.size()},
                     {"best_epoch", trained.best_epoch},
                     {"best_val_loss", trained.best_val_loss},
                     {"stopped_early", trained.stopped_early},
                     {"positive_weight", trained.positive_weight},
                     {"negative_weight", trained.negative_weight}};
  for (const auto& e : trained.epochs)
    rep["epochs"].push_back(
        {{"epoch", e.epoch}, {"train_loss", e.train_loss}, {"val_loss", e.val_loss}, {"val_auc", e.val_auc}});
  return rep;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Train ATENA's self-prediction head on rollouts of a pre-trained policy and store it in the "
      "checkpoint"};
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, Flags()); !st.ok()) return Fail(st);
  Options o;
  AddOptions(app, &o);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  const auto t_start = std::chrono::steady_clock::now();
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  if (flags.print_config()) return atena::app::PrintConfig("atena-train-head", *cfg, {"data", "learner"});
  if (auto st = CheckOptions(*cfg, &o); !st.ok()) return Fail(st);
  const std::string& checkpoint = cfg->learner().checkpoint();
  const atena::Task task = atena::config::ToTask(cfg->data().task());
  auto spec = SpecOf(cfg->data(), task);
  if (!spec.ok()) return Fail(spec.status());
  auto loaded = Load(checkpoint, *spec, task);
  if (!loaded.ok()) return Fail(loaded.status());
  const Inputs& in = **loaded;
  atena::HeadRolloutOptions ro;
  ro.threads = o.threads;
  ro.max_steps = cfg->agent().max_steps();
  ro.max_episodes = o.max_episodes;

  auto data = GatherTrainingData(in, ro, o);
  if (!data.ok()) return Fail(data.status());
  const int dim = in.loaded.policy->config().dim;
  adapt::SelfHead<float> head(dim, o.topt.seed);
  auto t0 = std::chrono::steady_clock::now();
  auto trained = adapt::TrainSelfHead(data->fit, data->stop, o.topt, &head);
  // Options were validated above: what is left is about the data (e.g. one class only).
  if (!trained.ok())
    return Fail(atena::Status::FailedPrecondition(
        trained.message() + " (roll out more episodes, add --sampled-rollouts, or --balance none)"));
  const double train_s = Seconds(t0);
  // The paper's head: fresh from the adapter's default seed, never trained.
  const adapt::SelfHead<float> fresh(dim, adapt::AdaptConfig{}.head_seed);

  Scorer scorer(head, fresh);
  if (auto st = scorer.Score("train_fit", data->fit); !st.ok()) return Fail(st);
  if (auto st = scorer.Score("train_val", data->val); !st.ok()) return Fail(st);
  nlohmann::json seconds = {
      {"load_data", in.load_s}, {"rollouts_train", data->rollout_s}, {"train_head", train_s}};
  if (auto st = ScoreOtherSplits(in, ro, &scorer, &seconds); !st.ok()) return Fail(st);

  if (auto st = WriteHeadCheckpoint(in, o.out, head, *trained, data->fit.size(),
                                    scorer.splits()["train_val"].value("auc", 0.0));
      !st.ok())
    return Fail(st);
  std::cerr << "atena-train-head: " << Seconds(t_start) << " s, best epoch " << trained->best_epoch << " of "
            << trained->epochs.size() << (trained->stopped_early ? " (stopped early)" : "") << ", "
            << data->fit.size() << " fit / " << data->val.size() << " validation episodes; wrote " << o.out
            << "\n";
  if (!o.report_file.empty()) {
    nlohmann::json rep = ReportJson(o, checkpoint, task, in, *data, *trained);
    rep["splits"] = scorer.splits();
    seconds["total"] = Seconds(t_start);
    rep["seconds"] = seconds;
    if (auto st = atena::WriteJsonFile(o.report_file, rep, 2); !st.ok()) return Fail(st);
  }
  return atena::app::kExitOk;
}
