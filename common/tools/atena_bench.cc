// atena-bench: the in-process experiment runner. Streams a split's episodes per seed through each
// method (sync mode, the paper's protocol), once or --passes times in a row through one learner,
// and reports the navigation metrics, the share of human-labeled episodes/steps, steps per
// episode, collapse-guard rollbacks, the person time the labels cost (the oracle's latency
// model), the self-head's accuracy and nav/adapt time per episode, as a console table (mean ±
// std over seeds), JSON and CSV, with per-pass figures. Sweeps: --sweep-lambda, --sweep-delta,
// --sweep-budget (one per run); --ablations (atena+ without each safeguard); --compare-sampling
// (uncertainty vs random vs consecutive at the same fraction); --plots DIR (PNG charts, gnuplot).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "common/adapt/self_head_train.h"
#include "common/app/exit_codes.h"
#include "common/app/process_flags.h"
#include "common/checkpoint/checkpoint.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/core/json_file.h"
#include "common/nav/experiment.h"
#include "common/nav/progress.h"
#include "common/tools/bench_plots.h"

namespace {

using atena::ExperimentConfig;
using atena::ExperimentResult;
using nlohmann::json;

// One table row before its seeds are run.
struct Variant {
  std::string label;     // row name: method plus the varied setting
  std::string series;    // method plus ablation: the line a sweep point belongs to in a chart
  std::string sweep;     // "lambda", "delta", "budget" or "" (none)
  double x = 0;          // the swept value
  std::string ablation;  // "-margin", ... or ""
  ExperimentConfig cfg;
};

struct Job {
  Variant v;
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
      {"--passes", "bench.passes", "Stream the shuffled split N times in a row through one learner"},
      {"--threads", "bench.threads", "Runs in parallel"}},
     atena::config::AdaptFlagRows(),
     {{"--sampling", "learner.sampling.kind", "Which episodes go to the oracle"},
      {"--fraction", "learner.sampling.fraction", "random/consecutive share of episodes"},
      {"--compare-sampling", "bench.compare_sampling",
       "atena with uncertainty, random and consecutive sampling at the uncertainty run's fraction"},
      {"--flip-rate", "oracle.flip_rate", "Oracle label-noise rate"},
      {"--latency-mean", "oracle.latency_mean_s",
       "Oracle's mean answer delay in seconds: the human time counted"},
      {"--latency-max", "oracle.latency_max_s", "Cap on the oracle's answer delay in seconds"},
      {"--sweep-lambda", "bench.sweep_lambda", "λ values, one row each"},
      {"--sweep-delta", "bench.sweep_delta", "δ values, one row each"},
      {"--sweep-budget", "bench.sweep_budget", "human_budget values, one row each (budget sampling)"},
      {"--ablations", "bench.ablations", "Every atena+ row once more without each safeguard"},
      {"--json", "bench.json", "Write every run and the summary as JSON"},
      {"--csv", "bench.csv", "Write one CSV row per run"},
      {"--plots", "bench.plots", "Write PNG charts (gnuplot), their data and script into DIR"},
      {"--plot-window", "bench.plot_window",
       "Running-SR moving average in episodes (0 = 10 % of the stream)"},
      {"--gnuplot", "bench.gnuplot", "The gnuplot program --plots runs"},
      {"--memory", "bench.memory",
       "House memory: off, episode (empty at every episode: the standard protocol), local or shared "
       "(carried over within a building: the persistent-environment protocol)"},
      {"--memory-agents", "bench.memory_agents",
       "Agents streaming disjoint parts of each building (k-th episode to agent k mod N)"},
      {"--memory-max-viewpoints", "agent.memory_bounds.max_viewpoints",
       "Memory bound: viewpoints per building"},
      {"--first-instruction", "bench.first_instruction",
       "Stream only the first instruction of each path (the memory tables' headline)"}}});

// Episodes already run in their building before them, in bins: the persistent-environment view.
constexpr int kRankBins[] = {0, 10, 25, 50};
std::string RankBinName(size_t b) {
  const int lo = kRankBins[b];
  if (b + 1 == std::size(kRankBins)) return "r" + std::to_string(lo) + "+";
  return "r" + std::to_string(lo) + "-" + std::to_string(kRankBins[b + 1] - 1);
}

// Rates that have no value when nothing was counted (a method without a self head) are null,
// not 0 %: the summary skips them.
json Rate(int total, double pct) { return total > 0 ? json(pct) : json(nullptr); }

// Per-pass figures of one run.
json PassRow(const atena::PassResult& p) {
  json j = atena::EvalResultToJson(p.eval, /*per_episode=*/false);
  j.erase("count");
  j["episodes"] = p.episodes;
  j["human_episodes"] = p.human_episodes;
  j["active_episodes_pct"] = p.episodes ? 100.0 * p.human_episodes / p.episodes : 0.0;
  j["rollbacks"] = p.rollbacks;
  j["steps_per_episode"] = p.steps_per_episode();
  j["person_seconds"] = p.person_seconds;
  return j;
}

// Metric values of one result, keyed as in atena-eval (every metric of the task), plus the run
// statistics and each pass's figures.
json Row(const ExperimentResult& r) {
  json j = atena::EvalResultToJson(r.eval, /*per_episode=*/false);
  j.erase("count");
  j["active_episodes_pct"] = r.active_episodes_pct();
  j["active_steps_pct"] = r.active_steps_pct();
  j["human_episodes"] = r.human_episodes;
  j["self_labeled"] = r.self_episodes;
  j["gated"] = r.gated_episodes;
  j["self_used"] = r.self_routed.total();
  j["updated"] = r.updated_episodes;
  j["rollbacks"] = r.rollbacks;
  j["steps_per_episode"] = r.steps_per_episode();
  j["person_seconds"] = r.person_seconds;
  j["human_min"] = r.person_seconds / 60.0;
  j["labels_per_person_hour"] = r.person_seconds > 0 ? json(r.labels_per_person_hour()) : json(nullptr);
  j["self_tp"] = r.self_all.tp;
  j["self_fp"] = r.self_all.fp;
  j["self_tn"] = r.self_all.tn;
  j["self_fn"] = r.self_all.fn;
  j["self_acc_all"] = Rate(r.self_all.total(), r.self_all.accuracy());
  j["self_acc_routed"] = Rate(r.self_routed.total(), r.self_routed.accuracy());
  // The head's discrimination and calibration on the stream (null without a head).
  j["self_auc"] = j["self_brier"] = j["self_ece"] = nullptr;
  if (auto m = atena::adapt::EvaluateHeadPredictions(r.self_prob, r.self_truth, {}); m.ok()) {
    if (std::isfinite(m->auc)) j["self_auc"] = m->auc;
    j["self_brier"] = m->brier;
    j["self_ece"] = m->ece;
  }
  j["nav_ms"] = r.nav_ms;
  j["adapt_ms"] = r.adapt_ms;
  j["memory_entries"] = r.memory_entries_mean;
  j["memory_entries_max"] = r.memory_entries_max;
  j["memory_kb"] = r.memory_bytes_mean / 1024.0;
  // Metrics by the number of episodes of the building run before (every pass pooled).
  const bool reverie = r.eval.task == atena::Task::kReverie;
  for (size_t b = 0; b < std::size(kRankBins); ++b) {
    const int lo = kRankBins[b], hi = b + 1 < std::size(kRankBins) ? kRankBins[b + 1] : 1 << 30;
    double sr = 0, spl = 0, tl = 0, ne = 0, rgs = 0;
    int n = 0;
    for (size_t i = 0; i < r.eval.episodes.size() && i < r.building_rank.size(); ++i) {
      if (r.building_rank[i] < lo || r.building_rank[i] >= hi) continue;
      const auto& sc = r.eval.episodes[i].scores;
      sr += sc.sr, spl += sc.spl, tl += sc.tl, ne += sc.ne, rgs += sc.rgs, ++n;
    }
    const std::string k = RankBinName(b);
    j[k + "_episodes"] = n;
    j["sr_" + k] = n ? json(100.0 * sr / n) : json(nullptr);
    j["spl_" + k] = n ? json(100.0 * spl / n) : json(nullptr);
    j["tl_" + k] = n ? json(tl / n) : json(nullptr);
    j["ne_" + k] = n ? json(ne / n) : json(nullptr);
    if (reverie) j["rgs_" + k] = n ? json(100.0 * rgs / n) : json(nullptr);
  }
  j["episodes"] = r.episodes;
  j["passes"] = static_cast<int>(r.passes.size());
  json passes = json::array();
  for (const auto& p : r.passes) passes.push_back(PassRow(p));
  j["per_pass"] = passes;
  return j;
}

// The settings a row ran with (what --ablations and atena+'s recipe change).
json Settings(const Job& job) {
  const auto& a = job.v.cfg.adapt;
  const auto& s = job.v.cfg.sampling;
  return {{"label", job.v.label},
          {"seed", job.seed},
          {"method", atena::adapt::MethodName(a.method)},
          {"ablation", job.v.ablation},
          {"lambda", a.lambda},
          {"delta", s.delta},
          {"sampling", atena::adapt::SamplingName(s.kind)},
          {"human_budget", s.human_budget},
          {"self_margin", a.self_margin},
          {"anchor", a.anchor},
          {"failure_lr_scale", a.failure_lr_scale},
          {"guard_window", a.guard_window},
          {"guard_z", a.guard_z}};
}

struct Stat {
  bool any = false;
  double mean = 0, sd = 0;
};
// Over the values that are numbers (null: not measured on that run).
Stat StatOf(const std::vector<const json*>& values) {
  std::vector<double> v;
  for (const json* x : values)
    if (x->is_number()) v.push_back(x->get<double>());
  Stat s;
  if (v.empty()) return s;
  s.any = true;
  for (double x : v) s.mean += x;
  s.mean /= v.size();
  double var = 0;
  for (double x : v) var += (x - s.mean) * (x - s.mean);
  s.sd = v.size() > 1 ? std::sqrt(var / (v.size() - 1)) : 0.0;
  return s;
}
json StatJson(const Stat& s) { return s.any ? json{{"mean", s.mean}, {"std", s.sd}} : json(nullptr); }
std::string StatText(const Stat& s) {
  if (!s.any) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f±%.2f", s.mean, s.sd);
  return buf;
}

// Columns sized to their widest cell; the first left-aligned.
void PrintTable(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width;
  auto cells = [](const std::string& s) {  // display width: UTF-8 continuation bytes take none
    size_t n = 0;
    for (unsigned char c : s) n += (c & 0xC0) != 0x80;
    return n;
  };
  for (const auto& r : rows)
    for (size_t c = 0; c < r.size(); ++c) {
      if (width.size() <= c) width.push_back(0);
      width[c] = std::max(width[c], cells(r[c]));
    }
  for (const auto& r : rows) {
    for (size_t c = 0; c < r.size(); ++c) {
      const std::string pad(width[c] - cells(r[c]), ' ');
      std::printf(c == 0 ? "%s%s" : "  %s%s", c == 0 ? r[c].c_str() : pad.c_str(),
                  c == 0 ? pad.c_str() : r[c].c_str());
    }
    std::printf("\n");
  }
}

std::string Short(double v, int chars) { return std::to_string(v).substr(0, chars); }

// Every atena+ variant once more with each safeguard back at atena's (the paper's) value.
// Safeguards the row does not use are skipped with a note (the row would repeat its parent).
// `has_head`: the checkpoint holds a trained self head (else no row uses one, and -head is moot).
std::vector<Variant> WithAblations(const std::vector<Variant>& variants, bool has_head) {
  const atena::adapt::AdaptConfig paper;
  std::vector<Variant> out;
  std::set<std::string> notes;
  for (const Variant& v : variants) {
    out.push_back(v);
    if (v.cfg.adapt.method != atena::adapt::Method::kAtenaPlus) continue;
    auto add = [&](const std::string& name, bool in_use, const std::string& why_not,
                   const std::function<void(ExperimentConfig*)>& undo) {
      if (!in_use) {
        notes.insert(name + ": " + why_not);
        return;
      }
      Variant a = v;
      a.label += " " + name;
      a.series += " " + name;
      a.ablation = name;
      undo(&a.cfg);
      out.push_back(std::move(a));
    };
    const auto& ad = v.cfg.adapt;
    add("-margin", ad.self_margin != paper.self_margin, "self_margin is already atena's",
        [&](ExperimentConfig* c) { c->adapt.self_margin = paper.self_margin; });
    add("-anchor", ad.anchor != paper.anchor, "anchor is already atena's",
        [&](ExperimentConfig* c) { c->adapt.anchor = paper.anchor; });
    add("-failure", ad.failure_lr_scale != paper.failure_lr_scale, "failure_lr_scale is already atena's",
        [&](ExperimentConfig* c) { c->adapt.failure_lr_scale = paper.failure_lr_scale; });
    add("-guard", ad.guard_window != paper.guard_window, "the collapse guard is already off",
        [&](ExperimentConfig* c) { c->adapt.guard_window = paper.guard_window; });
    // δ routing ignores the budget: on a budget sweep one such row per point would repeat itself.
    add("-budget", v.cfg.sampling.kind == atena::adapt::Sampling::kBudget && v.sweep != "budget",
        v.sweep == "budget" ? "not on --sweep-budget rows (δ routing has no budget)"
                            : "the row routes by δ already",
        [&](ExperimentConfig* c) { c->sampling.kind = atena::adapt::Sampling::kUncertainty; });
    add("-head", ad.use_pretrained_head && has_head,
        "trained self head in use (the checkpoint has none, or the row asks for the fresh head)",
        [&](ExperimentConfig* c) { c->adapt.use_pretrained_head = false; });
  }
  for (const auto& n : notes) std::cerr << "atena-bench: --ablations: no " << n << "\n";
  return out;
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
  {
    std::vector<std::string> sweeps;
    if (!bc.sweep_lambda().empty()) sweeps.push_back(flags.FlagFor("bench.sweep_lambda"));
    if (!bc.sweep_delta().empty()) sweeps.push_back(flags.FlagFor("bench.sweep_delta"));
    if (!bc.sweep_budget().empty()) sweeps.push_back(flags.FlagFor("bench.sweep_budget"));
    if (sweeps.size() > 1)
      return Fail(atena::Status::InvalidArgument(
          sweeps[0] + " and " + sweeps[1] + " were both given: one sweep per run (rows vary one setting)"));
  }

  const atena::Task task = atena::config::ToTask(cfg->data().task());
  ExperimentConfig base_cfg;
  base_cfg.adapt = atena::config::ToAdaptConfig(cfg->learner().adaptation());
  base_cfg.sampling = atena::config::ToSamplingConfig(cfg->learner().sampling(), cfg->seed());
  base_cfg.oracle = atena::config::ToOracleConfig(cfg->oracle(), cfg->seed());
  base_cfg.max_episodes = bc.max_episodes();
  base_cfg.max_steps = cfg->agent().max_steps();
  base_cfg.passes = bc.passes();
  base_cfg.memory = atena::config::ToExperimentMemory(bc.memory());
  base_cfg.memory_agents = bc.memory_agents();
  base_cfg.memory_bounds = atena::config::ToMemoryBounds(cfg->agent().memory_bounds());
  if (base_cfg.memory_agents > 1 && base_cfg.memory != ExperimentConfig().memory &&
      base_cfg.memory != atena::ExperimentMemory::kLocal &&
      base_cfg.memory != atena::ExperimentMemory::kShared)
    return Fail(atena::Status::InvalidArgument(flags.FlagFor("bench.memory_agents") +
                                               " needs --memory local or shared"));

  // Row variants: methods × (λ sweep | δ sweep | budget sweep | single), then the ablations.
  atena::proto::Learner given = cfg->learner();
  atena::config::KeepGiven(&given, "learner.", flags.origins());
  std::vector<Variant> variants;
  for (int mi : bc.methods()) {
    Variant m;
    m.cfg = base_cfg;
    m.cfg.adapt.method = atena::config::ToMethod(static_cast<atena::proto::Method>(mi));
    // atena+'s recipe fills the safeguards the configuration left unset (a no-op for the others).
    atena::config::ApplyRecipe(given, &m.cfg.adapt, &m.cfg.sampling);
    m.label = m.series = atena::adapt::MethodName(m.cfg.adapt.method);
    auto sweep = [&](const char* kind, double x, const std::string& text,
                     const std::function<void(ExperimentConfig*)>& set) {
      Variant v = m;
      v.sweep = kind;
      v.x = x;
      v.label += " " + text;
      set(&v.cfg);
      variants.push_back(std::move(v));
    };
    if (!bc.sweep_lambda().empty()) {
      for (double l : bc.sweep_lambda())
        sweep("lambda", l, "λ=" + Short(l, 4), [l](ExperimentConfig* c) { c->adapt.lambda = l; });
    } else if (!bc.sweep_delta().empty()) {
      for (double d : bc.sweep_delta())
        sweep("delta", d, "δ=" + Short(d, 5), [d](ExperimentConfig* c) { c->sampling.delta = d; });
    } else if (!bc.sweep_budget().empty()) {
      for (double b : bc.sweep_budget())
        sweep("budget", b, "budget=" + Short(b, 4), [b](ExperimentConfig* c) {
          c->sampling.kind = atena::adapt::Sampling::kBudget;
          c->sampling.human_budget = b;
        });
    } else {
      variants.push_back(m);
    }
  }
  if (bc.ablations()) {
    if (std::none_of(variants.begin(), variants.end(),
                     [](const Variant& v) { return v.cfg.adapt.method == atena::adapt::Method::kAtenaPlus; }))
      return Fail(atena::Status::InvalidArgument(flags.FlagFor("bench.ablations") +
                                                 ": no atena+ row to ablate; add atena+ to " +
                                                 flags.FlagFor("bench.methods")));
  }
  for (auto& v : variants)
    for (const atena::Status& s :
         {atena::adapt::ValidateAdaptConfig(v.cfg.adapt),
          atena::adapt::ValidateSamplingConfig(v.cfg.sampling), atena::ValidateOracleConfig(v.cfg.oracle)})
      if (!s.ok()) return Fail(s.WithContext(v.label));
  if (auto spec = atena::config::ToDatasetSpec(cfg->data()); !spec.ok()) return Fail(spec.status());
  if (flags.print_config())
    return atena::app::PrintConfig("atena-bench", *cfg, {"data", "learner", "agent", "oracle", "bench"});
  const std::string& checkpoint = cfg->learner().checkpoint();
  if (checkpoint.empty())
    return Fail(atena::Status::InvalidArgument("no checkpoint: give --checkpoint or learner.checkpoint"));
  // Charts come last: a missing gnuplot must stop the run before its hours of work, not after.
  if (!bc.plots().empty())
    if (auto g = atena::bench::FindGnuplot(bc.gnuplot()); !g.ok()) return Fail(g.status());
  const int threads = bc.threads();
  const bool compare_sampling = bc.compare_sampling();

  auto loaded = atena::LoadCheckpoint(checkpoint);
  if (!loaded.ok()) return Fail(loaded.status());
  if (bc.ablations()) variants = WithAblations(variants, loaded->self_head != nullptr);
  if (loaded->self_head == nullptr)
    for (const auto& v : variants)
      if (v.cfg.adapt.use_pretrained_head) {
        std::cerr << "atena-bench: " << checkpoint
                  << " has no trained self head (atena-train-head adds one): rows that ask for it use the "
                     "fresh head\n";
        break;
      }
  auto ds = atena::config::LoadData(cfg->data());
  if (!ds.ok()) return Fail(ds.status());
  const atena::EpisodeSet* episodes = ds->split(cfg->data().split());
  atena::EpisodeSet first_only;
  if (bc.first_instruction()) {
    first_only = atena::FirstInstructionPerPath(*episodes);
    std::cerr << "atena-bench: " << first_only.episodes.size() << " of " << episodes->episodes.size()
              << " episodes (the first instruction of each path)\n";
    episodes = &first_only;
  }
  auto enc = atena::app::MakeEncoder(*ds, *loaded, checkpoint, bc.memory() != atena::proto::Bench::OFF);
  if (!enc.ok()) return Fail(enc.status());
  atena::NavContext ctx{enc->get(), &loaded->tokenizer};
  const int per_pass = bc.max_episodes() > 0
                           ? std::min<int>(bc.max_episodes(), static_cast<int>(episodes->episodes.size()))
                           : static_cast<int>(episodes->episodes.size());

  auto run_all = [&](std::vector<Job>& jobs) -> bool {
    std::atomic<int> next{0}, done{0};
    std::atomic<long> streamed{0};
    const long total = static_cast<long>(jobs.size()) * per_pass * bc.passes();
    std::mutex mu;
    atena::ProgressBar bar("episodes");
    auto work = [&] {
      for (int i; (i = next.fetch_add(1)) < static_cast<int>(jobs.size());) {
        auto tick = [&](int, int) {
          const long s = ++streamed;
          std::lock_guard<std::mutex> lock(mu);
          bar.Update(s, total, std::to_string(done.load()) + "/" + std::to_string(jobs.size()) + " runs");
        };
        auto r = atena::RunExperiment(*loaded->policy, ctx, *ds, *episodes, jobs[i].v.cfg, tick);
        if (r.ok())
          jobs[i].result = std::move(r).value();
        else
          jobs[i].error = r.message();
        ++done;
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    bar.Finish();
    for (const auto& j : jobs)
      if (!j.error.empty()) {
        std::cerr << "atena-bench: " << j.v.label << " seed " << j.seed << ": " << j.error << "\n";
        return false;
      }
    return true;
  };
  auto make_jobs = [&](const std::vector<Variant>& vs) {
    std::vector<Job> jobs;
    for (const auto& v : vs)
      for (uint64_t s : bc.seeds()) {
        Job j;
        j.v = v;
        j.v.cfg.pretrained_head = loaded->self_head_params();  // used where adapt.use_pretrained_head
        j.seed = s;
        const atena::ExperimentSeeds seeds_s = atena::SeedsFor(s);
        j.v.cfg.order_seed = seeds_s.order;
        j.v.cfg.oracle.seed = seeds_s.oracle;
        j.v.cfg.sampling.seed = seeds_s.sampling;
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
      if (j.v.cfg.adapt.method == atena::adapt::Method::kAtena)
        frac += j.result.active_episodes_pct() / 100.0, ++count;
    if (count == 0)
      return Fail(atena::Status::InvalidArgument("--compare-sampling needs atena among --methods"));
    frac /= count;
    std::vector<Variant> extra;
    for (auto kind : {atena::adapt::Sampling::kRandom, atena::adapt::Sampling::kConsecutive}) {
      Variant v;
      v.cfg = base_cfg;
      v.cfg.adapt.method = atena::adapt::Method::kAtena;
      v.cfg.sampling.kind = kind;
      v.cfg.sampling.fraction = frac;
      v.label = v.series = std::string("atena ") + atena::adapt::SamplingName(kind);
      extra.push_back(v);
    }
    auto more = make_jobs(extra);
    if (!run_all(more)) return atena::app::kExitRuntime;
    jobs.insert(jobs.end(), more.begin(), more.end());
  }

  // Each run's figures once (the summary and the outputs read them).
  std::vector<json> rows;
  for (const auto& j : jobs) rows.push_back(Row(j.result));
  // Summaries: mean ± std over seeds per row label, in first-seen order.
  std::vector<std::string> labels;
  std::vector<const Variant*> label_variant;
  for (const auto& j : jobs)
    if (std::find(labels.begin(), labels.end(), j.v.label) == labels.end()) {
      labels.push_back(j.v.label);
      label_variant.push_back(&j.v);
    }
  auto runs_of = [&](const std::string& label) {
    std::vector<size_t> idx;
    for (size_t k = 0; k < jobs.size(); ++k)
      if (jobs[k].v.label == label) idx.push_back(k);
    return idx;
  };
  std::vector<std::string> cols = atena::HeadlineMetricNames(task);
  for (const char* c : {"active_episodes_pct", "active_steps_pct", "steps_per_episode", "rollbacks",
                        "human_min", "self_acc_all", "self_acc_routed", "nav_ms", "adapt_ms"})
    cols.push_back(c);
  const std::string last_bin = RankBinName(std::size(kRankBins) - 1);
  if (bc.memory() != atena::proto::Bench::OFF)
    for (const std::string& c : std::vector<std::string>{"sr_" + last_bin, "spl_" + last_bin, "memory_kb"})
      cols.push_back(c);
  std::vector<std::string> extra_cols = cols;  // JSON summary and CSV carry these too
  for (const char* c :
       {"labels_per_person_hour", "person_seconds", "human_episodes", "self_labeled", "gated", "self_used",
        "updated", "self_auc", "self_brier", "self_ece", "memory_entries", "memory_entries_max", "memory_kb"})
    if (std::find(extra_cols.begin(), extra_cols.end(), c) == extra_cols.end()) extra_cols.push_back(c);
  for (size_t b = 0; b < std::size(kRankBins); ++b) {
    const std::string k = RankBinName(b);
    for (const std::string& c :
         std::vector<std::string>{k + "_episodes", "sr_" + k, "spl_" + k, "tl_" + k, "ne_" + k})
      if (std::find(extra_cols.begin(), extra_cols.end(), c) == extra_cols.end()) extra_cols.push_back(c);
    if (task == atena::Task::kReverie) extra_cols.push_back("rgs_" + k);
  }
  std::vector<std::string> pass_cols = atena::MetricNames(task);
  for (const char* c : {"active_episodes_pct", "rollbacks", "steps_per_episode", "person_seconds"})
    pass_cols.push_back(c);
  auto header = [](const std::string& c) -> std::string {
    if (c == "active_episodes_pct") return "active_ep%";
    if (c == "active_steps_pct") return "active_st%";
    if (c == "steps_per_episode") return "steps/ep";
    if (c == "self_acc_all") return "self_acc%";
    if (c == "self_acc_routed") return "self_used%";
    if (c.rfind("sr_r", 0) == 0) return "SR@" + c.substr(4);
    if (c.rfind("spl_r", 0) == 0) return "SPL@" + c.substr(5);
    if (c == "memory_kb") return "mem_KB";
    return c;
  };
  auto stat = [&](const std::vector<size_t>& idx, const std::function<const json&(size_t)>& at) {
    std::vector<const json*> v;
    for (size_t k : idx) v.push_back(&at(k));
    return StatOf(v);
  };

  json summary = json::array();
  std::vector<std::vector<std::string>> table{{"method"}};
  for (const auto& c : cols) table[0].push_back(header(c));
  const int passes = bc.passes();
  std::vector<std::vector<std::string>> pass_sr{{"SR per pass"}}, pass_spl{{"SPL per pass"}};
  for (int p = 1; p <= passes; ++p) {
    pass_sr[0].push_back("pass " + std::to_string(p));
    pass_spl[0].push_back("pass " + std::to_string(p));
  }
  std::vector<atena::bench::PlotRow> plot_rows;
  for (size_t li = 0; li < labels.size(); ++li) {
    const std::string& label = labels[li];
    const Variant& v = *label_variant[li];
    const auto idx = runs_of(label);
    json s{{"label", label}, {"series", v.series}, {"sweep", v.sweep}, {"ablation", v.ablation}};
    if (!v.sweep.empty()) s["value"] = v.x;
    std::vector<std::string> line{label};
    for (const auto& c : extra_cols) {
      const Stat st = stat(idx, [&](size_t k) -> const json& { return rows[k][c]; });
      s[c] = StatJson(st);
      if (std::find(cols.begin(), cols.end(), c) != cols.end()) line.push_back(StatText(st));
    }
    table.push_back(line);
    json per = json::array();
    std::vector<std::string> sr_line{label}, spl_line{label};
    atena::bench::PlotRow pr;
    for (int p = 0; p < passes; ++p) {
      json e{{"pass", p + 1}};
      for (const auto& c : pass_cols)
        e[c] = StatJson(stat(idx, [&](size_t k) -> const json& { return rows[k]["per_pass"][p][c]; }));
      const Stat sr = stat(idx, [&](size_t k) -> const json& { return rows[k]["per_pass"][p]["sr"]; });
      const Stat spl = stat(idx, [&](size_t k) -> const json& { return rows[k]["per_pass"][p]["spl"]; });
      sr_line.push_back(StatText(sr));
      spl_line.push_back(StatText(spl));
      pr.per_pass.push_back({sr.mean, sr.sd, spl.mean, spl.sd});
      per.push_back(e);
    }
    s["per_pass"] = per;
    summary.push_back(s);
    pass_sr.push_back(sr_line);
    pass_spl.push_back(spl_line);

    pr.label = label;
    pr.series = v.series;
    pr.sweep = v.sweep;
    pr.x = v.x;
    const Stat sr = stat(idx, [&](size_t k) -> const json& { return rows[k]["sr"]; });
    const Stat spl = stat(idx, [&](size_t k) -> const json& { return rows[k]["spl"]; });
    const Stat human = stat(idx, [&](size_t k) -> const json& { return rows[k]["active_episodes_pct"]; });
    pr.sr = sr.mean, pr.sr_sd = sr.sd, pr.spl = spl.mean, pr.spl_sd = spl.sd;
    pr.human_pct = human.mean, pr.human_pct_sd = human.sd;
    // SR and SPL against the episodes already run in the building, in bins of 10, seeds pooled.
    {
      std::vector<std::array<double, 3>> bins;  // sr, spl, count
      for (size_t k : idx) {
        const auto& res = jobs[k].result;
        for (size_t i = 0; i < res.building_rank.size() && i < res.eval.episodes.size(); ++i) {
          const size_t b = static_cast<size_t>(res.building_rank[i] / 10);
          if (bins.size() <= b) bins.resize(b + 1, {0, 0, 0});
          bins[b][0] += res.eval.episodes[i].scores.sr;
          bins[b][1] += res.eval.episodes[i].scores.spl;
          bins[b][2] += 1;
        }
      }
      for (size_t b = 0; b < bins.size(); ++b)
        if (bins[b][2] > 0)
          pr.by_rank.push_back(
              {10.0 * b, 100.0 * bins[b][0] / bins[b][2], 100.0 * bins[b][1] / bins[b][2], bins[b][2]});
    }
    pr.success.assign(jobs[idx.front()].result.success.size(), 0.0);
    for (size_t k : idx)
      for (size_t i = 0; i < pr.success.size() && i < jobs[k].result.success.size(); ++i)
        pr.success[i] += jobs[k].result.success[i] / static_cast<double>(idx.size());
    // The reliability diagram pools the seeds' episodes (each seed alone has few per bin).
    std::vector<double> prob;
    std::vector<uint8_t> truth;
    for (size_t k : idx) {
      prob.insert(prob.end(), jobs[k].result.self_prob.begin(), jobs[k].result.self_prob.end());
      truth.insert(truth.end(), jobs[k].result.self_truth.begin(), jobs[k].result.self_truth.end());
    }
    if (auto m = atena::adapt::EvaluateHeadPredictions(prob, truth, {}); m.ok()) {
      json bins = json::array();
      for (const auto& b : m->bins) {
        pr.reliability.push_back({b.mean_predicted, b.observed, static_cast<double>(b.count)});
        bins.push_back({{"lo", b.lo},
                        {"hi", b.hi},
                        {"count", b.count},
                        {"mean_predicted", b.mean_predicted},
                        {"observed", b.observed}});
      }
      summary.back()["self_reliability"] = bins;  // pooled over the seeds
    }
    plot_rows.push_back(std::move(pr));
  }
  PrintTable(table);
  if (passes > 1) {
    std::printf("\n");
    PrintTable(pass_sr);
    std::printf("\n");
    PrintTable(pass_spl);
  }
  std::fflush(stdout);  // the table before any later message on stderr

  if (!bc.json().empty()) {
    json all;
    all["task"] = atena::TaskName(task);
    all["split"] = cfg->data().split();
    all["checkpoint"] = checkpoint;
    all["passes"] = passes;
    all["summary"] = summary;
    json runs = json::array();
    for (size_t k = 0; k < jobs.size(); ++k) {
      json r = rows[k];
      r.update(Settings(jobs[k]));
      // Each episode's success in stream order ("0"/"1"), for a running SR of one's own.
      std::string seq;
      for (uint8_t x : jobs[k].result.success) seq += x ? '1' : '0';
      r["success"] = seq;
      r["building_rank"] = jobs[k].result.building_rank;
      runs.push_back(r);
    }
    all["runs"] = runs;
    auto w = atena::WriteJsonFile(bc.json(), all, 2);
    if (!w.ok()) return Fail(w);
  }
  if (!bc.csv().empty()) {
    std::ofstream csv(bc.csv());
    if (!csv) return Fail(atena::Status::IoError(bc.csv() + ": cannot create"));
    auto cell = [&](const json& v) {
      if (v.is_number())
        csv << "," << v.get<double>();
      else
        csv << ",";  // not measured on this run
    };
    csv << "label,seed,method,ablation";
    for (const auto& c : extra_cols) csv << "," << c;
    if (passes > 1)
      for (int p = 1; p <= passes; ++p)
        for (const auto& c : pass_cols) csv << ",p" << p << "_" << c;
    csv << "\n";
    for (size_t k = 0; k < jobs.size(); ++k) {
      const json& r = rows[k];
      csv << '"' << jobs[k].v.label << "\"," << jobs[k].seed << ","
          << atena::adapt::MethodName(jobs[k].v.cfg.adapt.method) << "," << jobs[k].v.ablation;
      for (const auto& c : extra_cols) cell(r[c]);
      if (passes > 1)
        for (int p = 0; p < passes; ++p)
          for (const auto& c : pass_cols) cell(r["per_pass"][p][c]);
      csv << "\n";
    }
    if (!csv) return Fail(atena::Status::IoError(bc.csv() + ": cannot write"));
  }
  if (!bc.plots().empty()) {
    atena::bench::PlotOptions po;
    po.dir = bc.plots();
    po.gnuplot = bc.gnuplot();
    po.window = bc.plot_window();
    po.pass_length = passes > 1 ? per_pass : 0;
    auto pngs = atena::bench::WritePlots(plot_rows, po);
    if (!pngs.ok()) return Fail(pngs.status().WithContext("--plots"));
    for (const auto& p : *pngs) std::fprintf(stderr, "atena-bench: wrote %s\n", p.c_str());
  }
  return atena::app::kExitOk;
}
