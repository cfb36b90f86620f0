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

// ---- variants: the rows to run ----

// The effective lists: empty means every method, and the deployment seed's three runs.
void FillDefaultLists(atena::proto::Deployment* cfg) {
  atena::proto::Bench& bc = *cfg->mutable_bench();
  if (bc.methods().empty())
    for (int i = 0; i < atena::proto::Method_descriptor()->value_count(); ++i)
      bc.add_methods(
          static_cast<atena::proto::Method>(atena::proto::Method_descriptor()->value(i)->number()));
  if (bc.seeds().empty())
    for (uint64_t k = 0; k < 3; ++k) bc.add_seeds(cfg->seed() + k);
}

atena::Status CheckOneSweep(const atena::proto::Bench& bc, const atena::config::ConfigFlags& flags) {
  std::vector<std::string> sweeps;
  if (!bc.sweep_lambda().empty()) sweeps.push_back(flags.FlagFor("bench.sweep_lambda"));
  if (!bc.sweep_delta().empty()) sweeps.push_back(flags.FlagFor("bench.sweep_delta"));
  if (!bc.sweep_budget().empty()) sweeps.push_back(flags.FlagFor("bench.sweep_budget"));
  if (sweeps.size() > 1)
    return atena::Status::InvalidArgument(sweeps[0] + " and " + sweeps[1] +
                                          " were both given: one sweep per run (rows vary one setting)");
  return atena::Status::Ok();
}

// What every row starts from.
atena::Result<ExperimentConfig> BaseConfig(const atena::proto::Deployment& cfg,
                                           const atena::config::ConfigFlags& flags) {
  const atena::proto::Bench& bc = cfg.bench();
  ExperimentConfig base_cfg;
  base_cfg.adapt = atena::config::ToAdaptConfig(cfg.learner().adaptation());
  base_cfg.sampling = atena::config::ToSamplingConfig(cfg.learner().sampling(), cfg.seed());
  base_cfg.oracle = atena::config::ToOracleConfig(cfg.oracle(), cfg.seed());
  base_cfg.max_episodes = bc.max_episodes();
  base_cfg.max_steps = cfg.agent().max_steps();
  base_cfg.passes = bc.passes();
  base_cfg.memory = atena::config::ToExperimentMemory(bc.memory());
  base_cfg.memory_agents = bc.memory_agents();
  base_cfg.memory_bounds = atena::config::ToMemoryBounds(cfg.agent().memory_bounds());
  if (base_cfg.memory_agents > 1 && base_cfg.memory != ExperimentConfig().memory &&
      base_cfg.memory != atena::ExperimentMemory::kLocal &&
      base_cfg.memory != atena::ExperimentMemory::kShared)
    return atena::Status::InvalidArgument(flags.FlagFor("bench.memory_agents") +
                                          " needs --memory local or shared");
  return base_cfg;
}

// Row variants: methods × (λ sweep | δ sweep | budget sweep | single); the ablations come later.
std::vector<Variant> MethodVariants(const atena::proto::Deployment& cfg,
                                    const atena::config::ConfigFlags& flags,
                                    const ExperimentConfig& base_cfg) {
  const atena::proto::Bench& bc = cfg.bench();
  atena::proto::Learner given = cfg.learner();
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
  return variants;
}

atena::Status ValidateVariants(const std::vector<Variant>& variants, const atena::proto::Bench& bc,
                               const atena::config::ConfigFlags& flags) {
  if (bc.ablations() && std::none_of(variants.begin(), variants.end(), [](const Variant& v) {
        return v.cfg.adapt.method == atena::adapt::Method::kAtenaPlus;
      }))
    return atena::Status::InvalidArgument(flags.FlagFor("bench.ablations") +
                                          ": no atena+ row to ablate; add atena+ to " +
                                          flags.FlagFor("bench.methods"));
  for (const auto& v : variants)
    for (const atena::Status& s :
         {atena::adapt::ValidateAdaptConfig(v.cfg.adapt),
          atena::adapt::ValidateSamplingConfig(v.cfg.sampling), atena::ValidateOracleConfig(v.cfg.oracle)})
      if (!s.ok()) return s.WithContext(v.label);
  return atena::Status::Ok();
}

// The run as the flags and the configuration describe it, every value checked.
struct Plan {
  atena::proto::Deployment cfg;
  atena::Task task = atena::Task::kR2R;
  ExperimentConfig base_cfg;
  std::vector<Variant> variants;  // before the ablations (they need the checkpoint)
};

atena::Result<Plan> MakePlan(atena::proto::Deployment cfg, const atena::config::ConfigFlags& flags) {
  Plan plan;
  FillDefaultLists(&cfg);
  ATENA_RETURN_IF_ERROR(CheckOneSweep(cfg.bench(), flags));
  plan.task = atena::config::ToTask(cfg.data().task());
  ATENA_ASSIGN_OR_RETURN(plan.base_cfg, BaseConfig(cfg, flags));
  plan.variants = MethodVariants(cfg, flags, plan.base_cfg);
  ATENA_RETURN_IF_ERROR(ValidateVariants(plan.variants, cfg.bench(), flags));
  if (auto spec = atena::config::ToDatasetSpec(cfg.data()); !spec.ok()) return spec.status();
  plan.cfg = std::move(cfg);
  return plan;
}

// ---- jobs: the runs ----

// What every run reads: the policy, the episodes and their encoder.
struct Inputs {
  atena::LoadedPolicy loaded;
  atena::Dataset ds;
  atena::EpisodeSet first_only;
  const atena::EpisodeSet* episodes = nullptr;  // into ds, or first_only
  std::unique_ptr<atena::ObservationEncoder> enc;
  atena::NavContext ctx;
  int per_pass = 0;  // episodes streamed per pass
};

// Loads the checkpoint (adding the ablation rows it allows), the data and the encoder.
atena::Result<std::unique_ptr<Inputs>> LoadInputs(Plan* plan) {
  const atena::proto::Bench& bc = plan->cfg.bench();
  const std::string& checkpoint = plan->cfg.learner().checkpoint();
  auto in = std::make_unique<Inputs>();
  ATENA_ASSIGN_OR_RETURN(in->loaded, atena::LoadCheckpoint(checkpoint));
  if (bc.ablations()) plan->variants = WithAblations(plan->variants, in->loaded.self_head != nullptr);
  if (in->loaded.self_head == nullptr)
    for (const auto& v : plan->variants)
      if (v.cfg.adapt.use_pretrained_head) {
        std::cerr << "atena-bench: " << checkpoint
                  << " has no trained self head (atena-train-head adds one): rows that ask for it use the "
                     "fresh head\n";
        break;
      }
  ATENA_ASSIGN_OR_RETURN(in->ds, atena::config::LoadData(plan->cfg.data()));
  in->episodes = in->ds.split(plan->cfg.data().split());
  if (bc.first_instruction()) {
    in->first_only = atena::FirstInstructionPerPath(*in->episodes);
    std::cerr << "atena-bench: " << in->first_only.episodes.size() << " of " << in->episodes->episodes.size()
              << " episodes (the first instruction of each path)\n";
    in->episodes = &in->first_only;
  }
  ATENA_ASSIGN_OR_RETURN(in->enc, atena::app::MakeEncoder(in->ds, in->loaded, checkpoint,
                                                          bc.memory() != atena::proto::Bench::OFF));
  in->ctx = atena::NavContext{in->enc.get(), &in->loaded.tokenizer};
  const int n = static_cast<int>(in->episodes->episodes.size());
  in->per_pass = bc.max_episodes() > 0 ? std::min<int>(bc.max_episodes(), n) : n;
  return in;
}

// Each variant once per seed, with that seed's order, oracle and sampling seeds.
std::vector<Job> MakeJobs(const std::vector<Variant>& vs, const atena::proto::Bench& bc, const Inputs& in) {
  std::vector<Job> jobs;
  for (const auto& v : vs)
    for (uint64_t s : bc.seeds()) {
      Job j;
      j.v = v;
      j.v.cfg.pretrained_head = in.loaded.self_head_params();  // used where adapt.use_pretrained_head
      j.seed = s;
      const atena::ExperimentSeeds seeds_s = atena::SeedsFor(s);
      j.v.cfg.order_seed = seeds_s.order;
      j.v.cfg.oracle.seed = seeds_s.oracle;
      j.v.cfg.sampling.seed = seeds_s.sampling;
      jobs.push_back(j);
    }
  return jobs;
}

// Runs the jobs on `threads` threads with one progress bar; false (each failure told) when any failed.
bool RunAll(std::vector<Job>& jobs, const Inputs& in, int threads, int passes) {
  std::atomic<int> next{0}, done{0};
  std::atomic<long> streamed{0};
  const long total = static_cast<long>(jobs.size()) * in.per_pass * passes;
  std::mutex mu;
  atena::ProgressBar bar("episodes");
  auto work = [&] {
    for (int i; (i = next.fetch_add(1)) < static_cast<int>(jobs.size());) {
      auto tick = [&](int, int) {
        const long s = ++streamed;
        std::lock_guard<std::mutex> lock(mu);
        bar.Update(s, total, std::to_string(done.load()) + "/" + std::to_string(jobs.size()) + " runs");
      };
      auto r = atena::RunExperiment(*in.loaded.policy, in.ctx, in.ds, *in.episodes, jobs[i].v.cfg, tick);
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
}

// --compare-sampling: atena with random and consecutive sampling, matched to the uncertainty
// run's share of human-labeled episodes.
atena::Result<std::vector<Variant>> SamplingVariants(const std::vector<Job>& jobs,
                                                     const ExperimentConfig& base_cfg) {
  double frac = 0;
  int count = 0;
  for (const auto& j : jobs)
    if (j.v.cfg.adapt.method == atena::adapt::Method::kAtena)
      frac += j.result.active_episodes_pct() / 100.0, ++count;
  if (count == 0) return atena::Status::InvalidArgument("--compare-sampling needs atena among --methods");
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
  return extra;
}

// ---- summary: mean ± std over seeds per row ----

// The metrics each view shows: the console table, the JSON summary and CSV, each pass.
struct Columns {
  std::vector<std::string> table, all, pass;
};

Columns ColumnsFor(atena::Task task, bool memory) {
  Columns c;
  c.table = atena::HeadlineMetricNames(task);
  for (const char* k : {"active_episodes_pct", "active_steps_pct", "steps_per_episode", "rollbacks",
                        "human_min", "self_acc_all", "self_acc_routed", "nav_ms", "adapt_ms"})
    c.table.push_back(k);
  const std::string last_bin = RankBinName(std::size(kRankBins) - 1);
  if (memory)
    for (const std::string& k : std::vector<std::string>{"sr_" + last_bin, "spl_" + last_bin, "memory_kb"})
      c.table.push_back(k);
  c.all = c.table;  // JSON summary and CSV carry these too
  auto add = [&](const std::string& k) {
    if (std::find(c.all.begin(), c.all.end(), k) == c.all.end()) c.all.push_back(k);
  };
  for (const char* k :
       {"labels_per_person_hour", "person_seconds", "human_episodes", "self_labeled", "gated", "self_used",
        "updated", "self_auc", "self_brier", "self_ece", "memory_entries", "memory_entries_max", "memory_kb"})
    add(k);
  for (size_t b = 0; b < std::size(kRankBins); ++b) {
    const std::string k = RankBinName(b);
    for (const std::string& m :
         std::vector<std::string>{k + "_episodes", "sr_" + k, "spl_" + k, "tl_" + k, "ne_" + k})
      add(m);
    if (task == atena::Task::kReverie) c.all.push_back("rgs_" + k);
  }
  c.pass = atena::MetricNames(task);
  for (const char* k : {"active_episodes_pct", "rollbacks", "steps_per_episode", "person_seconds"})
    c.pass.push_back(k);
  return c;
}

std::string Header(const std::string& c) {
  if (c == "active_episodes_pct") return "active_ep%";
  if (c == "active_steps_pct") return "active_st%";
  if (c == "steps_per_episode") return "steps/ep";
  if (c == "self_acc_all") return "self_acc%";
  if (c == "self_acc_routed") return "self_used%";
  if (c.rfind("sr_r", 0) == 0) return "SR@" + c.substr(4);
  if (c.rfind("spl_r", 0) == 0) return "SPL@" + c.substr(5);
  if (c == "memory_kb") return "mem_KB";
  return c;
}

// The runs of one row label: their indices in the jobs, and each run's figures (Row).
struct RowRuns {
  const std::vector<Job>& jobs;
  std::vector<json>& rows;  // not const: a figure a run lacks reads as null (and is then there)
  std::vector<size_t> idx;

  Stat Stats(const std::function<const json&(size_t)>& at) const {
    std::vector<const json*> v;
    for (size_t k : idx) v.push_back(&at(k));
    return StatOf(v);
  }
  Stat Of(const std::string& c) const {
    return Stats([&](size_t k) -> const json& { return rows[k][c]; });
  }
  Stat OfPass(int p, const std::string& c) const {
    return Stats([&](size_t k) -> const json& { return rows[k]["per_pass"][p][c]; });
  }
};

// SR and SPL against the episodes already run in the building, in bins of 10, seeds pooled.
void AddRankBins(const RowRuns& runs, atena::bench::PlotRow* pr) {
  std::vector<std::array<double, 3>> bins;  // sr, spl, count
  for (size_t k : runs.idx) {
    const auto& res = runs.jobs[k].result;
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
      pr->by_rank.push_back(
          {10.0 * b, 100.0 * bins[b][0] / bins[b][2], 100.0 * bins[b][1] / bins[b][2], bins[b][2]});
}

// The chart figures of one row; the reliability bins also go into its JSON summary `s`.
atena::bench::PlotRow PlotRowOf(const RowRuns& runs, const Variant& v, atena::bench::PlotRow pr, json* s) {
  const auto& jobs = runs.jobs;
  const auto& idx = runs.idx;
  pr.label = v.label;
  pr.series = v.series;
  pr.sweep = v.sweep;
  pr.x = v.x;
  const Stat sr = runs.Of("sr"), spl = runs.Of("spl"), human = runs.Of("active_episodes_pct");
  pr.sr = sr.mean, pr.sr_sd = sr.sd, pr.spl = spl.mean, pr.spl_sd = spl.sd;
  pr.human_pct = human.mean, pr.human_pct_sd = human.sd;
  AddRankBins(runs, &pr);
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
    (*s)["self_reliability"] = bins;  // pooled over the seeds
  }
  return pr;
}

// Every view of the rows: the console tables, the JSON summary, the charts' rows.
struct Summary {
  json summary = json::array();
  std::vector<std::vector<std::string>> table{{"method"}}, pass_sr{{"SR per pass"}},
      pass_spl{{"SPL per pass"}};
  std::vector<atena::bench::PlotRow> plot_rows;
};

// One row label's line in every view.
void SummarizeRow(const RowRuns& runs, const Variant& v, const Columns& cols, int passes, Summary* out) {
  json s{{"label", v.label}, {"series", v.series}, {"sweep", v.sweep}, {"ablation", v.ablation}};
  if (!v.sweep.empty()) s["value"] = v.x;
  std::vector<std::string> line{v.label};
  for (const auto& c : cols.all) {
    const Stat st = runs.Of(c);
    s[c] = StatJson(st);
    if (std::find(cols.table.begin(), cols.table.end(), c) != cols.table.end()) line.push_back(StatText(st));
  }
  out->table.push_back(line);
  json per = json::array();
  std::vector<std::string> sr_line{v.label}, spl_line{v.label};
  atena::bench::PlotRow pr;
  for (int p = 0; p < passes; ++p) {
    json e{{"pass", p + 1}};
    for (const auto& c : cols.pass) e[c] = StatJson(runs.OfPass(p, c));
    const Stat sr = runs.OfPass(p, "sr"), spl = runs.OfPass(p, "spl");
    sr_line.push_back(StatText(sr));
    spl_line.push_back(StatText(spl));
    pr.per_pass.push_back({sr.mean, sr.sd, spl.mean, spl.sd});
    per.push_back(e);
  }
  s["per_pass"] = per;
  out->pass_sr.push_back(sr_line);
  out->pass_spl.push_back(spl_line);
  out->plot_rows.push_back(PlotRowOf(runs, v, std::move(pr), &s));
  out->summary.push_back(s);
}

// Mean ± std over seeds per row label, in first-seen order.
Summary Summarize(const std::vector<Job>& jobs, std::vector<json>& rows, const Columns& cols, int passes) {
  Summary out;
  for (const auto& c : cols.table) out.table[0].push_back(Header(c));
  for (int p = 1; p <= passes; ++p) {
    out.pass_sr[0].push_back("pass " + std::to_string(p));
    out.pass_spl[0].push_back("pass " + std::to_string(p));
  }
  std::vector<std::string> labels;
  for (const auto& j : jobs) {
    if (std::find(labels.begin(), labels.end(), j.v.label) != labels.end()) continue;
    labels.push_back(j.v.label);
    RowRuns runs{jobs, rows, {}};
    for (size_t k = 0; k < jobs.size(); ++k)
      if (jobs[k].v.label == j.v.label) runs.idx.push_back(k);
    SummarizeRow(runs, j.v, cols, passes, &out);
  }
  return out;
}

void PrintTables(const Summary& s, int passes) {
  PrintTable(s.table);
  if (passes > 1) {
    std::printf("\n");
    PrintTable(s.pass_sr);
    std::printf("\n");
    PrintTable(s.pass_spl);
  }
  std::fflush(stdout);  // the table before any later message on stderr
}

// ---- outputs: --json, --csv, --plots ----

atena::Status WriteJson(const Plan& plan, const std::vector<Job>& jobs, const std::vector<json>& rows,
                        const Summary& s) {
  json all;
  all["task"] = atena::TaskName(plan.task);
  all["split"] = plan.cfg.data().split();
  all["checkpoint"] = plan.cfg.learner().checkpoint();
  all["passes"] = plan.cfg.bench().passes();
  all["summary"] = s.summary;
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
  return atena::WriteJsonFile(plan.cfg.bench().json(), all, 2);
}

atena::Status WriteCsv(const std::string& path, const std::vector<Job>& jobs, const std::vector<json>& rows,
                       const Columns& cols, int passes) {
  std::ofstream csv(path);
  if (!csv) return atena::Status::IoError(path + ": cannot create");
  auto cell = [&](const json& v) {
    if (v.is_number())
      csv << "," << v.get<double>();
    else
      csv << ",";  // not measured on this run
  };
  csv << "label,seed,method,ablation";
  for (const auto& c : cols.all) csv << "," << c;
  if (passes > 1)
    for (int p = 1; p <= passes; ++p)
      for (const auto& c : cols.pass) csv << ",p" << p << "_" << c;
  csv << "\n";
  for (size_t k = 0; k < jobs.size(); ++k) {
    const json& r = rows[k];
    csv << '"' << jobs[k].v.label << "\"," << jobs[k].seed << ","
        << atena::adapt::MethodName(jobs[k].v.cfg.adapt.method) << "," << jobs[k].v.ablation;
    for (const auto& c : cols.all) cell(r[c]);
    if (passes > 1)
      for (int p = 0; p < passes; ++p)
        for (const auto& c : cols.pass) cell(r["per_pass"][p][c]);
    csv << "\n";
  }
  if (!csv) return atena::Status::IoError(path + ": cannot write");
  return atena::Status::Ok();
}

atena::Status WriteCharts(const atena::proto::Bench& bc, const Summary& s, int per_pass) {
  atena::bench::PlotOptions po;
  po.dir = bc.plots();
  po.gnuplot = bc.gnuplot();
  po.window = bc.plot_window();
  po.pass_length = bc.passes() > 1 ? per_pass : 0;
  ATENA_ASSIGN_OR_RETURN_WITH(const auto pngs, atena::bench::WritePlots(s.plot_rows, po), "--plots");
  for (const auto& p : pngs) std::fprintf(stderr, "atena-bench: wrote %s\n", p.c_str());
  return atena::Status::Ok();
}

atena::Status WriteOutputs(const Plan& plan, const std::vector<Job>& jobs, const std::vector<json>& rows,
                           const Columns& cols, const Summary& s, int per_pass) {
  const atena::proto::Bench& bc = plan.cfg.bench();
  if (!bc.json().empty()) ATENA_RETURN_IF_ERROR(WriteJson(plan, jobs, rows, s));
  if (!bc.csv().empty()) ATENA_RETURN_IF_ERROR(WriteCsv(bc.csv(), jobs, rows, cols, bc.passes()));
  if (!bc.plots().empty()) ATENA_RETURN_IF_ERROR(WriteCharts(bc, s, per_pass));
  return atena::Status::Ok();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ATENA experiment runner: test-time adaptation methods on a stream of episodes"};
  atena::config::ConfigFlags flags;
  if (auto st = flags.Register(app, kBenchFlags); !st.ok()) return Fail(st);
  if (auto code = atena::app::ParseCommandLine(app, argc, argv)) return *code;
  auto cfg = flags.Resolve();
  if (!cfg.ok()) return Fail(cfg.status());
  auto planned = MakePlan(std::move(cfg).value(), flags);
  if (!planned.ok()) return Fail(planned.status());
  Plan& plan = *planned;
  const atena::proto::Bench& bc = plan.cfg.bench();
  if (flags.print_config())
    return atena::app::PrintConfig("atena-bench", plan.cfg, {"data", "learner", "agent", "oracle", "bench"});
  if (plan.cfg.learner().checkpoint().empty())
    return Fail(atena::Status::InvalidArgument("no checkpoint: give --checkpoint or learner.checkpoint"));
  // Charts come last: a missing gnuplot must stop the run before its hours of work, not after.
  if (!bc.plots().empty())
    if (auto g = atena::bench::FindGnuplot(bc.gnuplot()); !g.ok()) return Fail(g.status());

  auto inputs = LoadInputs(&plan);
  if (!inputs.ok()) return Fail(inputs.status());
  const Inputs& in = **inputs;
  std::vector<Job> jobs = MakeJobs(plan.variants, bc, in);
  if (!RunAll(jobs, in, bc.threads(), bc.passes())) return atena::app::kExitRuntime;
  if (bc.compare_sampling()) {
    auto extra = SamplingVariants(jobs, plan.base_cfg);
    if (!extra.ok()) return Fail(extra.status());
    auto more = MakeJobs(*extra, bc, in);
    if (!RunAll(more, in, bc.threads(), bc.passes())) return atena::app::kExitRuntime;
    jobs.insert(jobs.end(), more.begin(), more.end());
  }

  // Each run's figures once (the summary and the outputs read them).
  std::vector<json> rows;
  for (const auto& j : jobs) rows.push_back(Row(j.result));
  const Columns cols = ColumnsFor(plan.task, bc.memory() != atena::proto::Bench::OFF);
  const Summary summary = Summarize(jobs, rows, cols, bc.passes());
  PrintTables(summary, bc.passes());
  if (auto st = WriteOutputs(plan, jobs, rows, cols, summary, in.per_pass); !st.ok()) return Fail(st);
  return atena::app::kExitOk;
}
