#include "common/config/config_flags.h"

#include <filesystem>
#include <set>

#include "common/config/config_file.h"
#include "common/config/state_dir.h"
#include "common/config/validate.h"

namespace atena::config {

const FlagTable& DataFlagRows() {
  static const FlagTable rows = {
      {"--world", "data.world", "Embedded-world directory (atena-world)"},
      {"--connectivity", "data.connectivity", "Real data: connectivity directory"},
      {"--train", "data.train", "Real data: train file (with --holdout-scans: the held-out split)"},
      {"--val", "data.val", "Real data: val_seen file"},
      {"--bbox", "data.bbox", "Object boxes (BBox dir or BBoxes.json)"},
      {"--episodes", "data.episodes",
       "Episode file(s) by name, FILE or SPLIT=FILE, repeatable (split: the file's name less R2R_/REVERIE_)"},
      {"--holdout-scans", "data.holdout_scans",
       "Real data: hold out this many train scans as split 'holdout'"},
      {"--features", "data.features", "Per-view image features, .h5/.hdf5 or R2R .tsv (image checkpoints)"},
      {"--features-cache-mb", "data.features_cache_mb", "Memory for decoded image features, MiB"},
      {"--task", "data.task", "Task"},
      {"--split", "data.split", "Split to stream: val_unseen | val_seen | holdout | train"},
  };
  return rows;
}

const FlagTable& DdsFlagRows() {
  static const FlagTable rows = {
      {"--domain", "dds.domain", "DDS domain id 0..232 (-1: $ATENA_DOMAIN_ID, else 0)"},
      {"--dds-profiles", "dds.profiles_file",
       "Fast DDS XML profiles (empty: $ATENA_DDS_PROFILES, else deploy/dds/profiles.xml)"},
      {"--dds-profile", "dds.profile", "Participant profile (loopback: nothing leaves 127.0.0.1)"},
      {"--discovery-server", "dds.discovery_server",
       "IPv4:port of a `fastdds discovery -i 0` server (atena_multihost only)"},
      {"--peers", "dds.peers", "atena_multihost without a discovery server: IPv4 addresses of the hosts"},
      {"--security", "dds.security_dir",
       "DDS-Security directory (deploy/security/make-pki.sh DIR); empty: unsecured"},
      {"--security-identity", "dds.security_identity",
       "Identity under the security directory (empty: the process's --id)"},
  };
  return rows;
}

const FlagTable& LogFlagRows() {
  static const FlagTable rows = {
      {"--log-level", "log.level", "Lowest log level written"},
      {"--log-file", "log.file", "Write logs to this file instead of stderr"},
  };
  return rows;
}

const FlagTable& AdaptFlagRows() {
  static const FlagTable rows = {
      {"--lambda", "learner.adaptation.lambda", "MEO mixture weight λ"},
      {"--delta", "learner.sampling.delta", "Uncertainty threshold δ on mean entropy"},
      {"--gamma", "learner.adaptation.gamma", "SAL BCE weight γ"},
      {"--lr-human", "learner.adaptation.lr_human", "AdamW lr, human-labeled episodes"},
      {"--lr-self", "learner.adaptation.lr_self", "AdamW lr, self-labeled episodes"},
      {"--tent-lr", "learner.adaptation.tent_lr", "TENT/FSTTA lr"},
      {"--group", "learner.adaptation.group", "Parameter group MEO/SAL adapt"},
      {"--persistent-optimizer", "learner.adaptation.persistent_optimizer", "Keep one AdamW across episodes"},
      {"--self-margin", "learner.adaptation.self_margin", "Self-labels update only when |p - 0.5| >= margin"},
      {"--anchor", "learner.adaptation.anchor", "Pull towards the pre-trained weights per update"},
      {"--failure-lr-scale", "learner.adaptation.failure_lr_scale", "lr multiplier of failure updates"},
      {"--guard-window", "learner.adaptation.guard_window",
       "Collapse guard: human labels per window (0 = off)"},
      {"--guard-z", "learner.adaptation.guard_z", "Collapse guard: standard errors below the first window"},
      {"--pretrained-head", "learner.adaptation.pretrained_head",
       "Start SAL from the checkpoint's trained self head"},
      {"--human-budget", "learner.sampling.human_budget",
       "Budget sampling: target share of episodes to people"},
      {"--budget-window", "learner.sampling.budget_window",
       "Budget sampling: episodes the quantile looks back on"},
  };
  return rows;
}

FlagTable Concat(std::initializer_list<FlagTable> tables) {
  FlagTable out;
  for (const auto& t : tables) out.insert(out.end(), t.begin(), t.end());
  return out;
}

namespace {

const FlagTable& EveryProcessRows() {
  static const FlagTable rows = {
      {"--state-dir", "state_dir",
       "Logs, journals, summaries and state by default (empty: $ATENA_STATE_DIR, else <source>/data/state)"},
  };
  return rows;
}

// What the help's usage column shows for a field.
std::string TypeName(const pb::FieldDescriptor* f) {
  if (f->is_repeated()) return "LIST";
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_INT64:
      return "INT";
    case pb::FieldDescriptor::CPPTYPE_UINT32:
    case pb::FieldDescriptor::CPPTYPE_UINT64:
      return "UINT";
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
    case pb::FieldDescriptor::CPPTYPE_FLOAT:
      return "FLOAT";
    case pb::FieldDescriptor::CPPTYPE_ENUM:
      return "NAME";
    case pb::FieldDescriptor::CPPTYPE_STRING:
      return f->options().GetExtension(proto::path) ? "PATH" : "TEXT";
    default:
      return "";
  }
}

std::string HelpFor(const FlagSpec& s, const pb::FieldDescriptor* f) {
  if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_BOOL) return s.help;
  if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_ENUM)
    return s.help + (f->is_repeated() ? " (comma-separated, of: " : " (") + EnumChoices(f->enum_type()) +
           (f->is_repeated() ? "" : "; default " + DefaultText(f)) + ")";
  if (f->is_repeated()) return s.help + " (comma-separated)";
  const std::string d = DefaultText(f);
  return d.empty() ? s.help : s.help + " (default: " + d + ")";
}

}  // namespace

Status ConfigFlags::Register(CLI::App& app, const FlagTable& table) {
  app.add_option("--config", config_path_,
                 "Deployment configuration (text proto, common/proto/config.proto); flags override it");
  app.add_flag("--print-config", print_,
               "Print the effective configuration (file, flags and defaults) as text proto and exit");
  std::set<std::string> fields;
  for (const FlagSpec& s : Concat({EveryProcessRows(), table})) {
    const pb::FieldDescriptor* f = FindField(proto::Deployment::descriptor(), s.field);
    if (f == nullptr || f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE)
      return Status::Internal(s.flag + " names no configuration field: '" + s.field + "'");
    if (!fields.insert(s.field).second) return Status::Internal("two flags set " + s.field);
    Bound& b = bound_.emplace_back();
    b.spec = s;
    b.field = f;
    const std::string help = HelpFor(s, f);
    if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_BOOL && !f->is_repeated())
      b.option = app.add_flag(s.flag, b.on, help);
    else
      b.option = app.add_option(s.flag, b.text, help)->type_name(TypeName(f));
    // A list flag may be given again and again (--episodes a.json --episodes b.json) as well as
    // comma-separated.
    if (f->is_repeated()) b.option->multi_option_policy(CLI::MultiOptionPolicy::Join)->delimiter(',');
  }
  return Status::Ok();
}

Result<proto::Deployment> ConfigFlags::Resolve() const {
  proto::Deployment d;
  origins_.clear();
  if (!config_path_.empty()) ATENA_RETURN_IF_ERROR(LoadConfigFile(config_path_, &d, &origins_));
  for (const Bound& b : bound_) {
    if (b.option->count() == 0) continue;
    pb::Message* parent = MutableParent(&d, b.spec.field);
    if (b.field->cpp_type() == pb::FieldDescriptor::CPPTYPE_BOOL && !b.field->is_repeated())
      parent->GetReflection()->SetBool(parent, b.field, b.on);
    else
      ATENA_RETURN_IF_ERROR(SetFromText(parent, b.field, b.text, b.spec.flag));
    // A flag replaces the file's value: its elements' origins go with it.
    for (auto it = origins_.lower_bound(b.spec.field + "["); it != origins_.end();) {
      if (it->first.rfind(b.spec.field + "[", 0) != 0) break;
      it = origins_.erase(it);
    }
    origins_[b.spec.field] = b.spec.flag;
  }
  FillDefaults(&d);
  d.set_state_dir(ResolveStateDir(d.state_dir()));
  // Flags' relative paths are the working directory's; the file's were made relative to it.
  ResolveRelativePaths(&d, std::filesystem::current_path());
  ATENA_RETURN_IF_ERROR(ValidateRanges(d, origins_));
  return d;
}

std::string ConfigFlags::FlagFor(const std::string& field) const {
  for (const Bound& b : bound_)
    if (b.spec.field == field) return b.spec.flag;
  return field;
}

}  // namespace atena::config
