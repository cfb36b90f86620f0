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

#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/core/json_file.h"
#include "common/nav/experiment.h"
#include "common/nav/progress.h"

namespace {

using atena::ExperimentConfig;
using atena::ExperimentResult;

struct Job {
  std::string label;  // row name: method plus the varied setting
  ExperimentConfig cfg;
  uint64_t seed = 0;
  ExperimentResult result;
  std::string error;
};

int Fail(const atena::Status& s) { return atena::app::Fail("atena-bench", s); }

using atena::config::FlagTable;
const FlagTable kBenchFlags = atena::config::Concat(
    {{{"--checkpoint", "learner.checkpoint", "Pre-trained policy (atena-pretrain); required"}},
     atena::config::DataFlagRows(),
     {{"--methods", "bench.methods", "Methods, one row each (empty: all)"},
      {"--seed", "seed", "Experiment seed S: the default --seeds are S, S+1, S+2"},
      {"--seeds", "bench.seeds", "Experiment seeds, one run each (empty: S, S+1, S+2 of --seed)"},
      {"--max-episodes", "bench.max_episodes", "Stream only the first N of the shuffled split (0 = all)"},
      {"--threads", "bench.threads", "Runs in parallel"}},
     atena::config::AdaptFlagRows(),
     {{"--sampling", "learner.sampling.kind", "Which episodes go to the oracle"},
      {"--fraction", "learner.sampling.fraction", "random/consecutive share of episodes"},
      {"--compare-sampling", "bench.compare_sampling",
       "atena with uncertainty, random and consecutive sampling at the uncertainty run's fraction"},
      {"--flip-rate", "oracle.flip_rate", "Oracle label-noise rate"},
      {"--sweep-lambda", "bench.sweep_lambda", "λ values, one row each"},
      {"--sweep-delta", "bench.sweep_delta", "δ values, one row each"},
      {"--json", "bench.json", "Write every run and the summary as JSON"},
      {"--csv", "bench.csv", "Write one CSV row per run"}}});

// Metric values of one result, keyed as in atena-eval (every metric of the task), plus the run
// statistics.
nlohmann::json Row(const ExperimentResult& r) {
  nlohmann::json j = atena::EvalResultToJson(r.eval, /*per_episode=*/false);
  j.erase("count");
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
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, kBenchFlags); !st.ok()) return Fail(st);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  atena::proto::Bench& bc = *cfg->mutable_bench();
  // The effective lists: empty means every method, and the deployment seed's three runs.
  if (bc.methods().empty())
    for (int i = 0; i < atena::proto::Method_descriptor()->value_count(); ++i)
      bc.add_methods(
          static_cast<atena::proto::Method>(atena::proto::Method_descriptor()->value(i)->number()));
  if (bc.seeds().empty())
    for (uint64_t k = 0; k < 3; ++k) bc.add_seeds(cfg->seed() + k);

  const atena::Task task = atena::config::ToTask(cfg->data().task());
  ExperimentConfig base_cfg;
  base_cfg.adapt = atena::config::ToAdaptConfig(cfg->learner().adaptation());
  base_cfg.sampling = atena::config::ToSamplingConfig(cfg->learner().sampling(), cfg->seed());
  base_cfg.oracle = atena::config::ToOracleConfig(cfg->oracle(), cfg->seed());
  base_cfg.max_episodes = bc.max_episodes();
  base_cfg.max_steps = cfg->agent().max_steps();

  // Row variants: methods × (λ sweep | δ sweep | single).
  std::vector<std::pair<std::string, ExperimentConfig>> variants;
  for (int mi : bc.methods()) {
    ExperimentConfig c = base_cfg;
    c.adapt.method = atena::config::ToMethod(static_cast<atena::proto::Method>(mi));
    const std::string name = atena::adapt::MethodName(c.adapt.method);
    if (!bc.sweep_lambda().empty()) {
      for (double l : bc.sweep_lambda()) {
        ExperimentConfig v = c;
        v.adapt.lambda = l;
        variants.emplace_back(name + " λ=" + std::to_string(l).substr(0, 4), v);
      }
    } else if (!bc.sweep_delta().empty()) {
      for (double d : bc.sweep_delta()) {
        ExperimentConfig v = c;
        v.sampling.delta = d;
        variants.emplace_back(name + " δ=" + std::to_string(d).substr(0, 5), v);
      }
    } else {
      variants.emplace_back(name, c);
    }
  }
  for (auto& [label, c] : variants)
    for (const atena::Status& s :
         {atena::adapt::ValidateAdaptConfig(c.adapt), atena::adapt::ValidateSamplingConfig(c.sampling),
          atena::ValidateOracleConfig(c.oracle)})
      if (!s.ok()) return Fail(s.WithContext(label));
  if (auto spec = atena::config::ToDatasetSpec(cfg->data()); !spec.ok()) return Fail(spec.status());
  if (flags.print_config())
    return atena::app::PrintConfig("atena-bench", *cfg, {"data", "learner", "agent", "oracle", "bench"});
  const std::string& checkpoint = cfg->learner().checkpoint();
  if (checkpoint.empty())
    return Fail(atena::Status::InvalidArgument("no checkpoint: give --checkpoint or learner.checkpoint"));
  const int threads = bc.threads();
  const bool compare_sampling = bc.compare_sampling();

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.status());
  auto ds = atena::config::LoadData(cfg->data());
  if (!ds.ok()) return Fail(ds.status());
  const atena::EpisodeSet* episodes = ds->split(cfg->data().split());
  atena::ObservationEncoder enc(ds->objects_or_null(), loaded->meta.visual_dim);
  if (auto fit = atena::app::CheckEncoderFits(enc, *loaded); !fit.ok()) return Fail(fit);
  atena::NavContext ctx{&enc, &loaded->tokenizer};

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
      for (uint64_t s : bc.seeds()) {
        Job j;
        j.label = label;
        j.cfg = c;
        j.seed = s;
        const atena::ExperimentSeeds seeds_s = atena::SeedsFor(s);
        j.cfg.order_seed = seeds_s.order;
        j.cfg.oracle.seed = seeds_s.oracle;
        j.cfg.sampling.seed = seeds_s.sampling;
        jobs.push_back(j);
      }
    return jobs;
  };

  std::vector<Job> jobs = make_jobs(variants);
  if (!run_all(jobs)) return atena::app::kExitRuntime;
  if (compare_sampling) {
    // Match random and consecutive to the uncertainty run's share of human-labeled episodes.
    double frac = 0;
    int count = 0;
    for (const auto& j : jobs)
      if (j.cfg.adapt.method == atena::adapt::Method::kAtena)
        frac += j.result.active_episodes_pct() / 100.0, ++count;
    if (count == 0)
      return Fail(atena::Status::InvalidArgument("--compare-sampling needs atena among --methods"));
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
    if (!run_all(more)) return atena::app::kExitRuntime;
    jobs.insert(jobs.end(), more.begin(), more.end());
  }

  // Summaries: mean ± std over seeds per row label, in first-seen order.
  std::vector<std::string> labels;
  for (const auto& j : jobs)
    if (std::find(labels.begin(), labels.end(), j.label) == labels.end()) labels.push_back(j.label);
  std::vector<std::string> cols = atena::HeadlineMetricNames(task);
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
        if (j.label == label) v.push_back(Row(j.result)[c].get<double>());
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
  if (!bc.json().empty()) {
    nlohmann::json all;
    all["task"] = atena::TaskName(task);
    all["split"] = cfg->data().split();
    all["checkpoint"] = checkpoint;
    all["summary"] = summary;
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& j : jobs) {
      nlohmann::json r = Row(j.result);
      r["label"] = j.label;
      r["seed"] = j.seed;
      r["lambda"] = j.cfg.adapt.lambda;
      r["delta"] = j.cfg.sampling.delta;
      runs.push_back(r);
    }
    all["runs"] = runs;
    auto w = atena::WriteJsonFile(bc.json(), all, 2);
    if (!w.ok()) return Fail(w);
  }
  if (!bc.csv().empty()) {
    std::ofstream csv(bc.csv());
    if (!csv) return Fail(atena::Status::IoError(bc.csv() + ": cannot create"));
    csv << "label,seed";
    for (const auto& c : cols) csv << "," << c;
    csv << "\n";
    for (const auto& j : jobs) {
      auto r = Row(j.result);
      csv << '"' << j.label << "\"," << j.seed;
      for (const auto& c : cols) csv << "," << r[c].get<double>();
      csv << "\n";
    }
  }
  return atena::app::kExitOk;
}
