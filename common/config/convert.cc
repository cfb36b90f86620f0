#include "common/config/convert.h"

#include "common/config/fields.h"
#include "common/core/label.h"
#include "common/nav/dataset.h"
#include "common/nav/experiment.h"

namespace atena::config {

adapt::Method ToMethod(proto::Method m) {
  switch (m) {
    case proto::BASE:
      return adapt::Method::kBase;
    case proto::TENT:
      return adapt::Method::kTent;
    case proto::FSTTA:
      return adapt::Method::kFstta;
    case proto::TENT_AL:
      return adapt::Method::kTentAl;
    case proto::FSTTA_AL:
      return adapt::Method::kFsttaAl;
    case proto::MEO_AL:
      return adapt::Method::kMeoAl;
    case proto::ATENA:
      return adapt::Method::kAtena;
    case proto::ATENA_PLUS:
      return adapt::Method::kAtenaPlus;
  }
  return adapt::Method::kBase;  // unreachable: every value is handled (-Wswitch)
}

Task ToTask(proto::Data::Task t) {
  switch (t) {
    case proto::Data::R2R:
      return Task::kR2R;
    case proto::Data::REVERIE:
      return Task::kReverie;
  }
  return Task::kR2R;
}

namespace {
adapt::Sampling ToSamplingKind(proto::Sampling::Kind k) {
  switch (k) {
    case proto::Sampling::UNCERTAINTY:
      return adapt::Sampling::kUncertainty;
    case proto::Sampling::RANDOM:
      return adapt::Sampling::kRandom;
    case proto::Sampling::CONSECUTIVE:
      return adapt::Sampling::kConsecutive;
    case proto::Sampling::ALL:
      return adapt::Sampling::kAll;
    case proto::Sampling::NONE:
      return adapt::Sampling::kNone;
    case proto::Sampling::BUDGET:
      return adapt::Sampling::kBudget;
  }
  return adapt::Sampling::kNone;
}
}  // namespace

adapt::AdaptConfig ToAdaptConfig(const proto::Adaptation& a) {
  adapt::AdaptConfig c;
  c.method = ToMethod(a.method());
  c.lambda = a.lambda();
  c.gamma = a.gamma();
  c.lr_human = a.lr_human();
  c.lr_self = a.lr_self();
  c.weight_decay = a.weight_decay();
  c.persistent_optimizer = a.persistent_optimizer();
  c.group = FlagName(proto::Adaptation::Group_descriptor()->FindValueByNumber(a.group()));
  c.detach_state = a.detach_state();
  c.head_seed = a.head_seed();
  c.tent_lr = a.tent_lr();
  c.fstta_fast_steps = a.fstta_fast_steps();
  c.fstta_slow_episodes = a.fstta_slow_episodes();
  c.fstta_slow_lr = a.fstta_slow_lr();
  c.fstta_ema = a.fstta_ema();
  c.fstta_lr_clamp_lo = a.fstta_lr_clamp_lo();
  c.fstta_lr_clamp_hi = a.fstta_lr_clamp_hi();
  c.self_margin = a.self_margin();
  c.anchor = a.anchor();
  c.failure_lr_scale = a.failure_lr_scale();
  c.guard_window = a.guard_window();
  c.guard_z = a.guard_z();
  c.use_pretrained_head = a.pretrained_head();
  return c;
}

adapt::SamplingConfig ToSamplingConfig(const proto::Sampling& s, uint64_t seed) {
  adapt::SamplingConfig c;
  c.kind = ToSamplingKind(s.kind());
  c.delta = s.delta();
  c.fraction = s.fraction();
  c.total_episodes = s.expected_episodes();
  c.seed = SeedsFor(seed).sampling;
  c.human_budget = s.human_budget();
  c.budget_window = s.budget_window();
  return c;
}

void ApplyRecipe(const proto::Learner& l, adapt::AdaptConfig* a, adapt::SamplingConfig* s) {
  if (a->method != adapt::Method::kAtenaPlus) return;
  const adapt::Recipe r = adapt::AtenaPlusRecipe();
  const proto::Adaptation& pa = l.adaptation();
  if (!pa.has_self_margin()) a->self_margin = r.self_margin;
  if (!pa.has_anchor()) a->anchor = r.anchor;
  if (!pa.has_failure_lr_scale()) a->failure_lr_scale = r.failure_lr_scale;
  if (!pa.has_guard_window()) a->guard_window = r.guard_window;
  if (!pa.has_guard_z()) a->guard_z = r.guard_z;
  if (!pa.has_pretrained_head()) a->use_pretrained_head = r.use_pretrained_head;
  const proto::Sampling& ps = l.sampling();
  if (!ps.has_kind()) s->kind = adapt::Sampling::kBudget;
  if (!ps.has_human_budget()) s->human_budget = r.human_budget;
}

OracleConfig ToOracleConfig(const proto::Oracle& o, uint64_t seed) {
  OracleConfig c;
  c.flip_rate = o.flip_rate();
  c.latency_mean_s = o.latency_mean_s();
  c.latency_max_s = o.latency_max_s();
  c.seed = SeedsFor(seed).oracle;
  return c;
}

memory::MemoryBounds ToMemoryBounds(const proto::MemoryBounds& b) {
  memory::MemoryBounds m;
  m.max_viewpoints = b.max_viewpoints();
  m.max_buildings = b.max_buildings();
  m.max_visit_ids = b.max_visit_ids();
  m.max_objects = b.max_objects();
  m.max_neighbours = b.max_neighbours();
  m.max_image_dim = b.max_image_dim();
  return m;
}

ExperimentMemory ToExperimentMemory(proto::Bench::Memory m) {
  switch (m) {
    case proto::Bench::OFF:
      return ExperimentMemory::kOff;
    case proto::Bench::EPISODE:
      return ExperimentMemory::kEpisode;
    case proto::Bench::LOCAL:
      return ExperimentMemory::kLocal;
    case proto::Bench::SHARED:
      return ExperimentMemory::kShared;
  }
  return ExperimentMemory::kOff;
}

memory::MemoryMode ToMemoryMode(proto::Agent::Memory m) {
  switch (m) {
    case proto::Agent::OFF:
      return memory::MemoryMode::kOff;
    case proto::Agent::LOCAL:
      return memory::MemoryMode::kLocal;
    case proto::Agent::SHARED:
      return memory::MemoryMode::kShared;
  }
  return memory::MemoryMode::kOff;
}

Result<DatasetSpec> ToDatasetSpec(const proto::Data& d) {
  const Task task = ToTask(d.task());
  DatasetSpec spec;
  if (!d.world().empty()) {
    if (!d.connectivity().empty())
      return Status::InvalidArgument(
          "give data.world (--world) or data.connectivity (--connectivity), not both");
    // The world's own file for the streamed split, unless a named file provides that split.
    const std::string own = d.split() == "holdout" ? "train" : d.split();
    bool named = false;
    for (const auto& e : d.episodes()) {
      const auto [label, file] = SplitLabel(e);
      named = named || (label.empty() ? SplitNameOfFile(file) : label) == own;
    }
    spec = WorldSpec(d.world(), task, named ? std::vector<std::string>{} : std::vector<std::string>{own});
  } else {
    if (d.connectivity().empty())
      return Status::InvalidArgument(
          "no dataset: give --world DIR (data.world), or --connectivity with --train/--val/--episodes");
    spec.task = task;
    spec.connectivity_dir = d.connectivity();
    if (!d.train().empty()) spec.split_files["train"] = d.train();
    if (!d.val().empty()) spec.split_files["val_seen"] = d.val();
    spec.bbox = d.bbox();
  }
  ATENA_RETURN_IF_ERROR(AddEpisodeFiles({d.episodes().begin(), d.episodes().end()}, &spec));
  spec.holdout_scans = d.holdout_scans();
  spec.features = d.features();
  spec.features_cache_bytes = static_cast<size_t>(d.features_cache_mb()) << 20;
  return spec;
}

Result<Dataset> LoadData(const proto::Data& d) {
  ATENA_ASSIGN_OR_RETURN(auto spec, ToDatasetSpec(d));
  auto ds = LoadDataset(spec);
  if (!ds.ok()) return ds.status();
  if (ds->split(d.split()) == nullptr) {
    std::string have;
    for (const auto& [name, set] : ds->splits) have += (have.empty() ? "" : ", ") + name;
    return Status::NotFound("no split '" + d.split() + "' in the dataset (it has " + have +
                            "); choose one with --split (data.split)");
  }
  return ds;
}

}  // namespace atena::config
