#include "common/app/process_flags.h"

namespace atena::app {

void AddDdsFlags(CLI::App& app, DdsFlags* f) {
  app.add_option("--domain", f->domain, "DDS domain id 0..232 (default: $ATENA_DOMAIN_ID, else 0)");
  app.add_option("--dds-profiles", f->profiles_file,
                 "Fast DDS XML profiles (default: $ATENA_DDS_PROFILES, else deploy/dds/profiles.xml)");
  app.add_option("--dds-profile", f->profile, "atena_loopback (nothing leaves 127.0.0.1) | atena_multihost")
      ->capture_default_str();
  app.add_option("--discovery-server", f->discovery_server,
                 "IPv4:port of a `fastdds discovery -i 0` server (atena_multihost only)");
}

Result<dds::NodeOptions> ResolveDds(const DdsFlags& f, const std::string& name) {
  auto domain = dds::ResolveDomain(f.domain);
  if (!domain.ok()) return domain.status();
  dds::NodeOptions o;
  o.domain_id = *domain;
  o.profiles_file = f.profiles_file;
  o.participant_profile = f.profile;
  o.discovery_server = f.discovery_server;
  o.name = name;
  return o;
}

void AddDataFlags(CLI::App& app, DataFlags* f) {
  app.add_option("--world", f->world, "Embedded-world directory (atena-world)");
  app.add_option("--connectivity", f->connectivity, "Real data: connectivity directory");
  app.add_option("--train", f->train, "Real data: train file (with --holdout-scans: the held-out split)");
  app.add_option("--val", f->val, "Real data: val_seen file");
  app.add_option("--bbox", f->bbox, "Object boxes (BBox dir or BBoxes.json)");
  app.add_option("--holdout-scans", f->holdout,
                 "Real data: hold out this many train scans as split 'holdout'")
      ->check(CLI::Range(0, 1000));
  app.add_option("--task", f->task, "r2r | reverie")->capture_default_str();
  app.add_option("--split", f->split, "Split to stream: val_unseen | val_seen | holdout | train")
      ->capture_default_str();
}

Result<Dataset> LoadData(const DataFlags& f) {
  auto task = ParseTask(f.task);
  if (!task.ok()) return task.status();
  DatasetSpec spec;
  if (!f.world.empty()) {
    if (!f.connectivity.empty()) return Status::Error("give --world or --connectivity, not both");
    spec = WorldSpec(f.world, *task, {f.split == "holdout" ? "train" : f.split});
  } else {
    if (f.connectivity.empty())
      return Status::Error("give --world DIR, or --connectivity with --train/--val");
    spec.task = *task;
    spec.connectivity_dir = f.connectivity;
    if (!f.train.empty()) spec.split_files["train"] = f.train;
    if (!f.val.empty()) spec.split_files["val_seen"] = f.val;
    spec.bbox = f.bbox;
  }
  spec.holdout_scans = f.holdout;
  auto ds = LoadDataset(spec);
  if (!ds.ok()) return ds.status();
  if (ds->split(f.split) == nullptr) return Status::Error("no split '" + f.split + "' in the dataset");
  return ds;
}

void AddAdaptFlags(CLI::App& app, adapt::AdaptConfig* ac) {
  app.add_option("--lambda", ac->lambda, "MEO mixture weight λ")->capture_default_str();
  app.add_option("--delta", ac->delta, "Uncertainty threshold δ on mean entropy")->capture_default_str();
  app.add_option("--gamma", ac->gamma, "SAL BCE weight γ")->capture_default_str();
  app.add_option("--lr-human", ac->lr_human, "AdamW lr, human-labeled episodes")->capture_default_str();
  app.add_option("--lr-self", ac->lr_self, "AdamW lr, self-labeled episodes")->capture_default_str();
  app.add_option("--tent-lr", ac->tent_lr, "TENT/FSTTA lr")->capture_default_str();
  app.add_option("--group", ac->group, "Parameter group MEO/SAL adapt: all | norm | head | body")
      ->capture_default_str();
  app.add_flag("--persistent-optimizer", ac->persistent_optimizer, "Keep one AdamW across episodes");
}

Status CheckEncoderFits(const ObservationEncoder& enc, const LoadedPolicy& policy) {
  if (enc.feature_dim() == policy.policy->config().candidate_dim) return Status::Ok();
  return Status::Error("checkpoint expects candidate features of width " +
                       std::to_string(policy.policy->config().candidate_dim) + ", the data gives " +
                       std::to_string(enc.feature_dim()));
}

void AddLogFlags(CLI::App& app, LogFlags* f) {
  app.add_option("--log-level", f->level, "trace | debug | info | warn | error | off")->capture_default_str();
  app.add_option("--log-file", f->file, "Write logs to this file instead of stderr");
}

}  // namespace atena::app
