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
int Usage(const std::string& m) { return Fail(atena::Status::InvalidArgument(m)); }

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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Train ATENA's self-prediction head on rollouts of a pre-trained policy and store it in the "
      "checkpoint"};
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, Flags()); !st.ok()) return Fail(st);
  std::string out, report_file, balance_name = "reweight";
  double val_fraction = 0.1;
  int threads = 2, max_episodes = 0;
  adapt::HeadTrainOptions topt;
  app.add_option("--out", out, "Checkpoint to write: the same policy with the trained head")->required();
  app.add_option("--report", report_file, "Write the training log and every split's metrics as JSON");
  app.add_option("--val-fraction", val_fraction,
                 "Share of the training paths held out to pick the epoch (never val_seen/unseen/holdout)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 0.5));
  app.add_option("--epochs", topt.max_epochs, "Most epochs")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--patience", topt.patience, "Stop after this many epochs without a better validation loss")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--batch", topt.batch_size, "Episodes per Adam step")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--lr", topt.lr, "Adam learning rate")->capture_default_str()->check(CLI::Range(1e-7, 1.0));
  app.add_option("--weight-decay", topt.weight_decay, "AdamW decoupled weight decay")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--balance", balance_name,
                 "Class imbalance: reweight (each class half of the loss) or none (the training base rate)")
      ->capture_default_str();
  int sampled_rollouts = 6;
  app.add_option("--sampled-rollouts", sampled_rollouts,
                 "Also train on this many rollouts per training episode with actions sampled from the policy")
      ->capture_default_str()
      ->check(CLI::Range(0, 100));
  app.add_option("--seed", topt.seed, "Head initialisation, batch order and the validation carve")
      ->capture_default_str();
  app.add_option("--threads", threads, "Rollout threads")->capture_default_str()->check(CLI::Range(1, 256));
  app.add_option("--max-episodes", max_episodes, "Roll out only the first N episodes of each split (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  const auto t_start = std::chrono::steady_clock::now();
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  if (flags.print_config()) return atena::app::PrintConfig("atena-train-head", *cfg, {"data", "learner"});
  auto balance = adapt::ParseClassBalance(balance_name);
  if (!balance.ok()) return Usage("--balance: " + balance.message());
  topt.balance = *balance;
  if (auto st = adapt::ValidateHeadTrainOptions(topt); !st.ok()) return Fail(st);
  const std::string& checkpoint = cfg->learner().checkpoint();
  if (checkpoint.empty()) return Usage("no checkpoint: give --checkpoint or learner.checkpoint");
  {
    // Fail before minutes of rollouts rather than at the end.
    const auto parent = std::filesystem::absolute(out).parent_path();
    if (!std::filesystem::is_directory(parent))
      return Usage("--out " + out + ": directory " + parent.string() + " does not exist");
    std::error_code e1, e2;
    if (std::filesystem::weakly_canonical(out, e1) == std::filesystem::weakly_canonical(checkpoint, e2))
      return Usage("--out is the input checkpoint: write the policy with its head to another file");
  }

  const auto& d = cfg->data();
  const atena::Task task = atena::config::ToTask(d.task());
  auto spec = atena::config::ToDatasetSpec(d);
  if (!spec.ok()) return Fail(spec.status());
  if (!d.world().empty()) {
    atena::DatasetSpec all = atena::WorldSpec(d.world(), task, {"train", "val_seen", "val_unseen"});
    all.holdout_scans = spec->holdout_scans;
    all.features = spec->features;
    all.features_cache_bytes = spec->features_cache_bytes;
    *spec = all;
  }
  if (spec->split_files.count("train") == 0)
    return Usage("the head trains on the train split: give --world DIR or --train FILE");

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.status());
  if (loaded->meta.task != atena::TaskName(task))
    return Usage("checkpoint " + checkpoint + " was trained for " + loaded->meta.task + ", --task is " +
                 atena::TaskName(task));
  if (loaded->self_head)
    std::cerr << "atena-train-head: " << checkpoint << " already holds a self head; it is replaced\n";
  const auto t_load = std::chrono::steady_clock::now();
  auto ds = atena::LoadDataset(*spec);
  if (!ds.ok()) return Fail(ds.status());
  // A memory policy's rollouts carry each building's memory over (CollectHeadRollouts).
  auto enc = atena::app::MakeEncoder(*ds, *loaded, checkpoint, loaded->meta.memory_version != 0);
  if (!enc.ok()) return Fail(enc.status());
  const double load_s = Seconds(t_load);
  atena::NavContext ctx{enc->get(), &loaded->tokenizer};
  atena::HeadRolloutOptions ro;
  ro.threads = threads;
  ro.max_steps = cfg->agent().max_steps();
  ro.max_episodes = max_episodes;
  auto collect = [&](const std::string& split) -> atena::Result<atena::HeadRollouts> {
    atena::ProgressBar bar("rollouts " + split);
    auto r =
        atena::CollectHeadRollouts(*loaded->policy, ctx, ds->graphs, *ds->split(split), ds->objects_or_null(),
                                   ro, [&](int done, int total) { bar.Update(done, total); });
    bar.Finish();
    if (!r.ok()) return r.status().WithContext(split);
    return r;
  };

  // Training data: the train split's rollouts, split by path into a fit part and the validation
  // part that picks the epoch.
  auto t0 = std::chrono::steady_clock::now();
  auto train = collect("train");
  if (!train.ok()) return Fail(train.status());
  const double train_rollout_s = Seconds(t0);
  const std::vector<uint8_t> is_val = adapt::CarveByGroup(train->path_index, val_fraction, topt.seed);
  std::vector<int> fit_rows, val_rows;
  for (int i = 0; i < train->data.size(); ++i) (is_val[i] ? val_rows : fit_rows).push_back(i);
  if (val_rows.empty() || fit_rows.empty())
    return Fail(atena::Status::InvalidArgument("too few training paths to carve a validation part (" +
                                               std::to_string(train->data.size()) + " episodes)"));
  adapt::HeadData fit = adapt::SelectRows(train->data, fit_rows);
  const adapt::HeadData val = adapt::SelectRows(train->data, val_rows);
  // Extra rollouts with sampled actions: the same policy in more varied and more often failed
  // episodes. They join the fit part, and the stopping set beside the greedy validation episodes
  // (which alone hold only a few failures); train_val's metrics stay the greedy episodes'.
  adapt::HeadData stop = val;
  for (int k = 1; k <= sampled_rollouts; ++k) {
    atena::HeadRolloutOptions so = ro;
    so.mode = atena::ActionMode::kSample;
    so.seed = topt.seed + static_cast<uint64_t>(k);
    atena::ProgressBar bar("sampled rollouts " + std::to_string(k));
    auto more = atena::CollectHeadRollouts(*loaded->policy, ctx, ds->graphs, *ds->split("train"),
                                           ds->objects_or_null(), so,
                                           [&](int done, int total) { bar.Update(done, total); });
    bar.Finish();
    if (!more.ok()) return Fail(more.status().WithContext("train (sampled)"));
    adapt::AppendRows(&fit, adapt::SelectRows(more->data, fit_rows));
    adapt::AppendRows(&stop, adapt::SelectRows(more->data, val_rows));
    std::cerr << "atena-train-head: sampled rollouts " << k << ": SR " << more->eval.mean.sr << "\n";
  }

  const int dim = loaded->policy->config().dim;
  adapt::SelfHead<float> head(dim, topt.seed);
  t0 = std::chrono::steady_clock::now();
  auto trained = adapt::TrainSelfHead(fit, stop, topt, &head);
  // Options were validated above: what is left is about the data (e.g. one class only).
  if (!trained.ok())
    return Fail(atena::Status::FailedPrecondition(
        trained.message() + " (roll out more episodes, add --sampled-rollouts, or --balance none)"));
  const double train_s = Seconds(t0);
  // The paper's head: fresh from the adapter's default seed, never trained.
  const adapt::SelfHead<float> fresh(dim, adapt::AdaptConfig{}.head_seed);

  nlohmann::json splits;
  std::printf("%-12s %6s %6s %7s %7s %7s %7s %7s | %-22s %-22s %-22s | fresh acc/auc\n", "split", "count",
              "SR%", "acc", "AUC", "Brier", "ECE", "pred+", "acc@0.1 (kept)", "acc@0.2 (kept)",
              "acc@0.3 (kept)");
  auto score = [&](const std::string& name, const adapt::HeadData& data, double sr) -> atena::Status {
    auto m = adapt::EvaluateHeadPredictions(adapt::PredictSuccess(head, data.states), data.success);
    if (!m.ok()) return m.status().WithContext(name);
    auto f = adapt::EvaluateHeadPredictions(adapt::PredictSuccess(fresh, data.states), data.success);
    if (!f.ok()) return f.status().WithContext(name);
    splits[name] = MetricsJson(*m);
    splits[name]["policy_sr"] = sr;
    splits[name]["fresh_head"] = MetricsJson(*f);
    std::printf("%-12s %6d %6.1f %7.3f %7.3f %7.3f %7.3f %7.3f |", name.c_str(), m->count, sr, m->accuracy,
                m->auc, m->brier, m->ece, m->predicted_positive_rate);
    for (const auto& a : m->margins) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.3f (%.0f%%)", a.accuracy, 100 * a.kept_share);
      std::printf(" %-22s", buf);
    }
    std::printf("| %.3f/%.3f\n", f->accuracy, f->auc);
    return atena::Status::Ok();
  };
  auto base_sr = [](const adapt::HeadData& h) {
    double s = 0;
    for (uint8_t v : h.success) s += v;
    return 100.0 * s / h.size();
  };
  if (auto st = score("train_fit", fit, base_sr(fit)); !st.ok()) return Fail(st);
  if (auto st = score("train_val", val, base_sr(val)); !st.ok()) return Fail(st);
  nlohmann::json seconds = {
      {"load_data", load_s}, {"rollouts_train", train_rollout_s}, {"train_head", train_s}};
  for (const auto& [name, set] : ds->splits) {
    if (name == "train") continue;
    t0 = std::chrono::steady_clock::now();
    auto r = collect(name);
    if (!r.ok()) return Fail(r.status());
    seconds["rollouts_" + name] = Seconds(t0);
    if (auto st = score(name, r->data, r->eval.mean.sr); !st.ok()) return Fail(st);
  }

  atena::CheckpointMeta meta = loaded->meta;
  char note[160];
  std::snprintf(note, sizeof note, "self head: %d training episodes, epoch %d, train_val AUC %.3f",
                fit.size(), trained->best_epoch, splits["train_val"].value("auc", 0.0));
  meta.notes += (meta.notes.empty() ? "" : "; ") + std::string(note);
  if (auto st = atena::SaveCheckpoint(out, *loaded->policy, loaded->tokenizer, meta, &head.params());
      !st.ok())
    return Fail(st);
  std::cerr << "atena-train-head: " << Seconds(t_start) << " s, best epoch " << trained->best_epoch << " of "
            << trained->epochs.size() << (trained->stopped_early ? " (stopped early)" : "") << ", "
            << fit.size() << " fit / " << val.size() << " validation episodes; wrote " << out << "\n";

  if (!report_file.empty()) {
    nlohmann::json rep;
    rep["checkpoint"] = checkpoint;
    rep["out"] = out;
    rep["task"] = atena::TaskName(task);
    rep["holdout_scans"] = ds->holdout;
    rep["options"] = {{"max_epochs", topt.max_epochs},
                      {"patience", topt.patience},
                      {"batch_size", topt.batch_size},
                      {"lr", topt.lr},
                      {"weight_decay", topt.weight_decay},
                      {"balance", adapt::ClassBalanceName(topt.balance)},
                      {"seed", topt.seed},
                      {"sampled_rollouts", sampled_rollouts},
                      {"val_fraction", val_fraction},
                      {"max_episodes", max_episodes}};
    rep["training"] = {{"fit_episodes", fit.size()},
                       {"val_episodes", val.size()},
                       {"stopping_episodes", stop.size()},
                       {"best_epoch", trained->best_epoch},
                       {"best_val_loss", trained->best_val_loss},
                       {"stopped_early", trained->stopped_early},
                       {"positive_weight", trained->positive_weight},
                       {"negative_weight", trained->negative_weight}};
    for (const auto& e : trained->epochs)
      rep["epochs"].push_back({{"epoch", e.epoch},
                               {"train_loss", e.train_loss},
                               {"val_loss", e.val_loss},
                               {"val_auc", e.val_auc}});
    rep["splits"] = splits;
    seconds["total"] = Seconds(t_start);
    rep["seconds"] = seconds;
    if (auto st = atena::WriteJsonFile(report_file, rep, 2); !st.ok()) return Fail(st);
  }
  return atena::app::kExitOk;
}
