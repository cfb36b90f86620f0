#include "common/app/process_flags.h"

#include <iostream>

#include "common/app/exit_codes.h"
#include "common/app/logging.h"
#include "common/config/config_file.h"
#include "common/config/convert.h"
#include "common/config/fields.h"

namespace atena::app {

std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  app.footer(kExitCodeHelp);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive as "errors" with exit code 0; CLI11 prints what each needs.
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }
  return std::nullopt;
}

int Fail(const std::string& process, const Status& s) {
  std::cerr << process << ": " << s.message() << "\n";
  return ExitCodeFor(s);
}

int PrintConfig(const std::string& process, const proto::Deployment& d,
                const std::vector<std::string>& sections) {
  proto::Deployment out = d;
  config::KeepSections(&out, sections);
  std::cout << "# " << process << ": effective configuration (schema: common/proto/config.proto)\n"
            << config::ConfigText(out);
  return kExitOk;
}

Result<dds::NodeOptions> ToNodeOptions(const proto::Dds& d, const std::string& name) {
  auto domain = dds::ResolveDomain(d.domain());
  if (!domain.ok()) return Status::InvalidArgument(domain.message());
  dds::NodeOptions o;
  o.domain_id = *domain;
  o.profiles_file = d.profiles_file();
  o.participant_profile = config::FlagName(proto::Dds::Profile_descriptor()->FindValueByNumber(d.profile()));
  o.discovery_server = d.discovery_server();
  o.name = name;
  return o;
}

Status SetupLogging(const std::string& process, const proto::Log& log, const std::string& default_file) {
  const std::string level = config::FlagName(proto::Log::Level_descriptor()->FindValueByNumber(log.level()));
  return SetupLogging(process, level, log.file().empty() ? default_file : log.file());
}

Status CheckEncoderFits(const ObservationEncoder& enc, const LoadedPolicy& policy) {
  if (enc.feature_dim() == policy.policy->config().candidate_dim) return Status::Ok();
  return Status::InvalidArgument("checkpoint expects candidate features of width " +
                                 std::to_string(policy.policy->config().candidate_dim) + ", the data gives " +
                                 std::to_string(enc.feature_dim()));
}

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
  proto::Data d;
  const auto* task = proto::Data::Task_descriptor()->FindValueByName(f.task == "reverie" ? "REVERIE" : "R2R");
  if (f.task != "r2r" && f.task != "reverie")
    return Status::InvalidArgument("--task '" + f.task + "' is not r2r or reverie");
  d.set_task(static_cast<proto::Data::Task>(task->number()));
  d.set_world(f.world);
  d.set_connectivity(f.connectivity);
  d.set_train(f.train);
  d.set_val(f.val);
  d.set_bbox(f.bbox);
  d.set_split(f.split);
  d.set_holdout_scans(f.holdout);
  return config::LoadData(d);
}

void AddLogFlags(CLI::App& app, LogFlags* f) {
  app.add_option("--log-level", f->level, "trace | debug | info | warn | error | off")->capture_default_str();
  app.add_option("--log-file", f->file, "Write logs to this file instead of stderr");
}

}  // namespace atena::app
