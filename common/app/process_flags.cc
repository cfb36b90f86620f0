#include "common/app/process_flags.h"

#include <iostream>

#include "common/app/exit_codes.h"
#include "common/app/logging.h"
#include "common/config/config_file.h"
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
  o.peers.assign(d.peers().begin(), d.peers().end());
  o.name = name;
  o.security_dir = d.security_dir();
  // Each main names its participant "<binary> <id>": the id is the identity unless one is given.
  o.security_identity =
      !d.security_identity().empty() ? d.security_identity() : name.substr(name.find_last_of(' ') + 1);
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

Result<std::unique_ptr<ObservationEncoder>> MakeEncoder(const Dataset& ds, const LoadedPolicy& policy,
                                                        const std::string& checkpoint, bool memory_on) {
  const CheckpointMeta& m = policy.meta;
  if (m.memory_version != 0 && !memory_on)
    return Status::InvalidArgument(checkpoint + " was trained with the house memory (layout " +
                                   std::to_string(m.memory_version) +
                                   "): run it with a memory, --memory local or shared (agent.memory)");
  if (m.memory_version == 0 && memory_on)
    return Status::InvalidArgument(
        checkpoint +
        " was trained without the house memory: run it with --memory off, or use a "
        "checkpoint made with atena-pretrain --memory");
  const ViewFeatureCache* images = ds.features_or_null();
  const std::string kind = std::string("'") + CandidateInputName(m.input) + "'";
  if (UsesImage(m.input) && images == nullptr)
    return Status::InvalidArgument(checkpoint + " was trained on image features (input " + kind +
                                   ", D = " + std::to_string(m.image_dim) +
                                   "): give the feature file with --features FILE (data.features)");
  if (!UsesImage(m.input) && images != nullptr)
    return Status::InvalidArgument(
        checkpoint + " was trained on object bags (input 'objects'): it cannot read " + "--features " +
        images->file().path() +
        "; drop --features, or use a checkpoint made with atena-pretrain --input image");
  if (images != nullptr && images->dim() != m.image_dim)
    return Status::InvalidArgument(
        checkpoint + " was trained on image features of D = " + std::to_string(m.image_dim) + "; " +
        images->file().path() + " has D = " + std::to_string(images->dim()));
  auto enc = std::make_unique<ObservationEncoder>(ds.objects_or_null(), m.visual_dim, m.input, images);
  enc->set_memory_version(m.memory_version);
  ATENA_RETURN_IF_ERROR(CheckEncoderFits(*enc, policy).WithContext(checkpoint));
  return enc;
}

}  // namespace atena::app
