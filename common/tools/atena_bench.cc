// atena-bench: the in-process experiment runner. Streams a split's episodes once per seed through
// each method (sync mode, the paper's protocol) and reports the navigation metrics, the share of
// human-labeled episodes/steps, the self-head confusion and nav/adapt time per episode, as a
// console table (mean ± std over seeds), JSON and CSV. Sweeps: --sweep-lambda, --sweep-delta,
// --compare-sampling (uncertainty vs random vs consecutive at the same fraction).
#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/core/json_file.h"
#include "common/nav/experiment.h"
#include "common/nav/progress.h"

namespace {

using atena::ExperimentConfig;
using atena::ExperimentResult;

struct Job {
  std::string label;  // row name: method plus the varied setting
  ExperimentConfig cfg;
  int seed = 0;
  ExperimentResult result;
  std::string error;
};

int Fail(const std::string& m) {
  std::cerr << "atena-bench: " << m << "\n";
  return 1;
}

std::vector<double> ParseList(const std::string& s, std::string* err) {
  std::vector<double> out;
  size_t pos = 0;
  while (pos < s.size()) {
    size_t end = s.find(',', pos);
    if (end == std::string::npos) end = s.size();
    const std::string item = s.substr(pos, end - pos);
    try {
      size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (...) {
      *err = "'" + item + "' is not a number";
      return {};
    }
    pos = end + 1;
  }
  return out;
}

// Metric values of one result, keyed as in atena-eval plus the run statistics.
nlohmann::json Row(const ExperimentResult& r, atena::Task task) {
  nlohmann::json j;
  const auto& m = r.eval.mean;
  j["tl"] = m.tl;
  j["ne"] = m.ne;
  j["sr"] = m.sr;
  j["osr"] = m.osr;
  j["spl"] = m.spl;
  if (task == atena::Task::kReverie) {
    j["rgs"] = m.rgs;
    j["rgspl"] = m.rgspl;
  }
  j["active_episodes_pct"] = r.active_episodes_pct();
  j["active_steps_pct"] = r.active_steps_pct();
  j["self_labeled"] = r.self_episodes;
  j["updated"] = r.updated_episodes;
  j["self_tp"] = r.self_all.tp;
  j["self_fp"] = r.self_all.fp;
  j["self_tn"] = r.self_all.tn;
  j["self_fn"] = r.self_all.fn;
  j["self_acc_all"] = r.self_all.accuracy();
  j["self_acc_routed"] = r.self_routed.accuracy();
  j["nav_ms"] = r.nav_ms;
  j["adapt_ms"] = r.adapt_ms;
  j["episodes"] = r.episodes;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ATENA experiment runner: test-time adaptation methods on a stream of episodes"};
  std::string world, connectivity, train_file, val_file, bbox, checkpoint, task_name = "r2r";
  std::string split = "val_unseen", methods_arg = "base,tent,fstta,tent-al,fstta-al,meo-al,atena";
  std::string seeds_arg = "1,2,3", sweep_lambda, sweep_delta, out_json, out_csv,
              sampling_name = "uncertainty";
  int holdout = 0, threads = 2, max_episodes = 0;
  bool compare_sampling = false;
  atena::adapt::AdaptConfig ac;
  atena::OracleConfig oc;
  double fraction = 0.5;
  app.add_option("--checkpoint", checkpoint, "Pre-trained policy (atena-pretrain)")->required();
  app.add_option("--world", world, "Embedded-world directory");
  app.add_option("--connectivity", connectivity, "Real data: connectivity directory");
  app.add_option("--train", train_file,
                 "Real data: train file (with --holdout-scans: the held-out scans are the test split)");
  app.add_option("--val", val_file, "Real data: val_seen file");
  app.add_option("--bbox", bbox, "Object boxes (BBox dir or BBoxes.json)");
  app.add_option("--holdout-scans", holdout,
                 "Real data: held-out train scans (same seed as atena-pretrain's)")
      ->capture_default_str();
  app.add_option("--task", task_name, "r2r | reverie")->capture_default_str();
  app.add_option("--split", split, "Split to stream (val_unseen, val_seen, holdout)")->capture_default_str();
  app.add_option("--methods", methods_arg, "Comma-separated methods")->capture_default_str();
  app.add_option("--seeds", seeds_arg, "Comma-separated episode-order seeds")->capture_default_str();
  app.add_option("--max-episodes", max_episodes, "Stream only the first N of the shuffled split (0 = all)")
      ->capture_default_str();
  app.add_option("--threads", threads, "Runs in parallel")->capture_default_str()->check(CLI::Range(1, 64));
  atena::app::AddAdaptFlags(app, &ac);
  app.add_option("--sampling", sampling_name, "uncertainty | random | consecutive | all | none")
      ->capture_default_str();
  app.add_option("--fraction", fraction, "random/consecutive share of episodes")->capture_default_str();
  app.add_flag("--compare-sampling", compare_sampling,
               "atena with uncertainty, random and consecutive sampling at the uncertainty run's fraction");
  app.add_option("--flip-rate", oc.flip_rate, "Oracle label-noise rate")->capture_default_str();
  app.add_option("--sweep-lambda", sweep_lambda, "Comma-separated λ values (one row each)");
  app.add_option("--sweep-delta", sweep_delta, "Comma-separated δ values (one row each)");
  app.add_option("--json", out_json, "Write every run and the summary as JSON");
  app.add_option("--csv", out_csv, "Write one CSV row per run");
  CLI11_PARSE(app, argc, argv);

  auto task = atena::ParseTask(task_name);
  if (!task.ok()) return Fail(task.message());
  auto sampling = atena::adapt::ParseSampling(sampling_name);
  if (!sampling.ok()) return Fail(sampling.message());
  std::string err;
  std::vector<double> seeds = ParseList(seeds_arg, &err);
  if (!err.empty() || seeds.empty()) return Fail("--seeds: " + (err.empty() ? "empty" : err));
  for (double sd : seeds)
    if (sd < 0 || sd != std::floor(sd) || sd > 1e15)
      return Fail("--seeds: " + std::to_string(sd) + " is not a whole number >= 0");
  std::vector<atena::adapt::Method> methods;
  for (size_t pos = 0; pos < methods_arg.size();) {
    size_t end = methods_arg.find(',', pos);
    if (end == std::string::npos) end = methods_arg.size();
    auto m = atena::adapt::ParseMethod(methods_arg.substr(pos, end - pos));
    if (!m.ok()) return Fail("--methods: " + m.message());
    methods.push_back(*m);
    pos = end + 1;
  }

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.message());
  atena::DatasetSpec spec;
  if (!world.empty()) {
    spec = atena::WorldSpec(world, *task, {split == "holdout" ? "train" : split});
  } else {
    if (connectivity.empty()) return Fail("give --world DIR, or --connectivity with --train/--val");
    spec.task = *task;
    spec.connectivity_dir = connectivity;
    if (!train_file.empty()) spec.split_files["train"] = train_file;
    if (!val_file.empty()) spec.split_files["val_seen"] = val_file;
    spec.bbox = bbox;
  }
  spec.holdout_scans = holdout;
  auto ds = atena::LoadDataset(spec);
  if (!ds.ok()) return Fail(ds.message());
  const atena::EpisodeSet* episodes = ds->split(split);
  if (episodes == nullptr) return Fail("no split '" + split + "' in the dataset");
  atena::ObservationEncoder enc(ds->objects_or_null(), loaded->meta.visual_dim);
  if (auto fit = atena::app::CheckEncoderFits(enc, *loaded); !fit.ok()) return Fail(fit.message());
  atena::NavContext ctx{&enc, &loaded->tokenizer};

  ExperimentConfig base_cfg;
  base_cfg.adapt = ac;
  base_cfg.oracle = oc;
  base_cfg.max_episodes = max_episodes;
  base_cfg.sampling.kind = *sampling;
  base_cfg.sampling.delta = ac.delta;
  base_cfg.sampling.fraction = fraction;
  auto st = atena::adapt::ValidateAdaptConfig(ac);
  if (!st.ok()) return Fail(st.message());

  // Row variants: methods × (λ sweep | δ sweep | single).
  std::vector<std::pair<std::string, ExperimentConfig>> variants;
  std::vector<double> lambdas = sweep_lambda.empty() ? std::vector<double>{} : ParseList(sweep_lambda, &err);
  if (!err.empty()) return Fail("--sweep-lambda: " + err);
  std::vector<double> deltas = sweep_delta.empty() ? std::vector<double>{} : ParseList(sweep_delta, &err);
  if (!err.empty()) return Fail("--sweep-delta: " + err);
  for (auto m : methods) {
    ExperimentConfig c = base_cfg;
    c.adapt.method = m;
    const std::string name = atena::adapt::MethodName(m);
    if (!lambdas.empty()) {
      for (double l : lambdas) {
        ExperimentConfig v = c;
        v.adapt.lambda = l;
        variants.emplace_back(name + " λ=" + std::to_string(l).substr(0, 4), v);
      }
    } else if (!deltas.empty()) {
      for (double d : deltas) {
        ExperimentConfig v = c;
        v.adapt.delta = d;
        v.sampling.delta = d;
        variants.emplace_back(name + " δ=" + std::to_string(d).substr(0, 5), v);
      }
    } else {
      variants.emplace_back(name, c);
    }
  }
  for (auto& [label, c] : variants) {
    auto s = atena::adapt::ValidateAdaptConfig(c.adapt);
    if (!s.ok()) return Fail(label + ": " + s.message());
  }

  auto run_all = [&](std::vector<Job>& jobs) -> bool {
    std::atomic<int> next{0}, done{0};
    std::mutex mu;
    atena::ProgressBar bar("runs");
    auto work = [&] {
      for (int i; (i = next.fetch_add(1)) < static_cast<int>(jobs.size());) {
        auto r = atena::RunExperiment(*loaded->policy, ctx, *ds, *episodes, jobs[i].cfg);
        if (r.ok())
          jobs[i].result = std::move(r).value();
        else
          jobs[i].error = r.message();
        std::lock_guard<std::mutex> lock(mu);
        bar.Update(++done, static_cast<long>(jobs.size()), jobs[i].label);
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    bar.Finish();
    for (const auto& j : jobs)
      if (!j.error.empty()) {
        std::cerr << "atena-bench: " << j.label << " seed " << j.seed << ": " << j.error << "\n";
        return false;
      }
    return true;
  };
  auto make_jobs = [&](const std::vector<std::pair<std::string, ExperimentConfig>>& vs) {
    std::vector<Job> jobs;
    for (const auto& [label, c] : vs)
      for (double s : seeds) {
        Job j;
        j.label = label;
        j.cfg = c;
        j.seed = static_cast<int>(s);
        const atena::ExperimentSeeds seeds_s = atena::SeedsFor(static_cast<uint64_t>(s));
        j.cfg.order_seed = seeds_s.order;
        j.cfg.oracle.seed = seeds_s.oracle;
        j.cfg.sampling.seed = seeds_s.sampling;
        jobs.push_back(j);
      }
    return jobs;
  };

  std::vector<Job> jobs = make_jobs(variants);
  if (!run_all(jobs)) return 1;
  if (compare_sampling) {
    // Match random and consecutive to the uncertainty run's share of human-labeled episodes.
    double frac = 0;
    int count = 0;
    for (const auto& j : jobs)
      if (j.cfg.adapt.method == atena::adapt::Method::kAtena)
        frac += j.result.active_episodes_pct() / 100.0, ++count;
    if (count == 0) return Fail("--compare-sampling needs atena among --methods");
    frac /= count;
    std::vector<std::pair<std::string, ExperimentConfig>> extra;
    for (auto kind : {atena::adapt::Sampling::kRandom, atena::adapt::Sampling::kConsecutive}) {
      ExperimentConfig c = base_cfg;
      c.adapt.method = atena::adapt::Method::kAtena;
      c.sampling.kind = kind;
      c.sampling.fraction = frac;
      extra.emplace_back(std::string("atena ") + atena::adapt::SamplingName(kind), c);
    }
    auto more = make_jobs(extra);
    if (!run_all(more)) return 1;
    jobs.insert(jobs.end(), more.begin(), more.end());
  }

  // Summaries: mean ± std over seeds per row label, in first-seen order.
  std::vector<std::string> labels;
  for (const auto& j : jobs)
    if (std::find(labels.begin(), labels.end(), j.label) == labels.end()) labels.push_back(j.label);
  const bool rev = *task == atena::Task::kReverie;
  std::vector<std::string> cols = {"tl", "ne", "sr", "osr", "spl"};
  if (rev) cols = {"tl", "sr", "osr", "spl", "rgs", "rgspl"};
  for (const char* c : {"active_episodes_pct", "active_steps_pct", "self_acc_all", "nav_ms", "adapt_ms"})
    cols.push_back(c);
  nlohmann::json summary = nlohmann::json::array();
  std::printf("%-22s", "method");
  for (const auto& c : cols)
    std::printf(" %15s", c == "active_episodes_pct" ? "active_ep%"
                         : c == "active_steps_pct"  ? "active_st%"
                         : c == "self_acc_all"      ? "self_acc%"
                                                    : c.c_str());
  std::printf("\n");
  for (const auto& label : labels) {
    nlohmann::json s;
    s["label"] = label;
    std::printf("%-22s", label.c_str());
    for (const auto& c : cols) {
      std::vector<double> v;
      for (const auto& j : jobs)
        if (j.label == label) v.push_back(Row(j.result, *task)[c].get<double>());
      double mean = 0, var = 0;
      for (double x : v) mean += x;
      mean /= v.size();
      for (double x : v) var += (x - mean) * (x - mean);
      const double sd = v.size() > 1 ? std::sqrt(var / (v.size() - 1)) : 0.0;
      s[c] = {{"mean", mean}, {"std", sd}};
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.2f±%.2f", mean, sd);
      std::printf(" %15s", buf);
    }
    std::printf("\n");
    summary.push_back(s);
  }
  if (!out_json.empty()) {
    nlohmann::json all;
    all["task"] = task_name;
    all["split"] = split;
    all["checkpoint"] = checkpoint;
    all["summary"] = summary;
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& j : jobs) {
      nlohmann::json r = Row(j.result, *task);
      r["label"] = j.label;
      r["seed"] = j.seed;
      r["lambda"] = j.cfg.adapt.lambda;
      r["delta"] = j.cfg.adapt.delta;
      runs.push_back(r);
    }
    all["runs"] = runs;
    auto w = atena::WriteJsonFile(out_json, all, 2);
    if (!w.ok()) return Fail(w.message());
  }
  if (!out_csv.empty()) {
    std::ofstream csv(out_csv);
    if (!csv) return Fail(out_csv + ": cannot create");
    csv << "label,seed";
    for (const auto& c : cols) csv << "," << c;
    csv << "\n";
    for (const auto& j : jobs) {
      auto r = Row(j.result, *task);
      csv << '"' << j.label << "\"," << j.seed;
      for (const auto& c : cols) csv << "," << r[c].get<double>();
      csv << "\n";
    }
  }
  return 0;
}
