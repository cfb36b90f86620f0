#include "common/dds/node.h"

#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastrtps/utils/IPLocator.h>

#include <cstdlib>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <mutex>

#include "common/dds/security.h"

namespace atena::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// The guid prefix `fastdds discovery -i 0` uses (the server id is its last byte... of the first).
constexpr const char* kServerPrefix = "44.53.00.5f.45.50.52.4f.53.49.4d.41";

Result<int> ParseDomain(const std::string& s, const std::string& where) {
  try {
    size_t used = 0;
    int v = std::stoi(s, &used);
    if (used == s.size() && v >= 0 && v <= 232) return v;
  } catch (...) {
  }
  return Status::InvalidArgument(where + ": domain id '" + s + "' is not a whole number in 0..232");
}

// Profiles are process-wide in Fast DDS: load each file once.
std::mutex g_profiles_mu;
std::vector<std::string> g_loaded_profiles;

Status LoadProfiles(const std::string& file) {
  std::lock_guard<std::mutex> lock(g_profiles_mu);
  for (const auto& f : g_loaded_profiles)
    if (f == file) return Status::Ok();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec))
    return Status::NotFound("DDS profiles file not found: " + file);
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(file) !=
      ReturnCode_t::RETCODE_OK)
    return Status::Corruption("DDS profiles file " + file + " could not be parsed (Fast DDS logged why)");
  g_loaded_profiles.push_back(file);
  return Status::Ok();
}

Status AddDiscoveryServer(const std::string& hostport, fdds::DomainParticipantQos* qos) {
  const size_t colon = hostport.rfind(':');
  if (colon == std::string::npos || colon == 0)
    return Status::InvalidArgument("--discovery-server '" + hostport + "' is not host:port");
  const std::string host = hostport.substr(0, colon);
  int port = 0;
  try {
    size_t used = 0;
    port = std::stoi(hostport.substr(colon + 1), &used);
    if (used != hostport.size() - colon - 1) port = 0;
  } catch (...) {
  }
  if (port <= 0 || port > 65535)
    return Status::InvalidArgument("--discovery-server '" + hostport + "': bad port");
  eprosima::fastrtps::rtps::Locator_t loc;
  if (!eprosima::fastrtps::rtps::IPLocator::setIPv4(loc, host))
    return Status::InvalidArgument("--discovery-server '" + hostport + "': host must be an IPv4 address");
  loc.port = static_cast<uint32_t>(port);
  eprosima::fastdds::rtps::RemoteServerAttributes server;
  server.ReadguidPrefix(kServerPrefix);
  server.metatrafficUnicastLocatorList.push_back(loc);
  auto& disc = qos->wire_protocol().builtin.discovery_config;
  disc.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
  disc.m_DiscoveryServers.push_back(server);
  return Status::Ok();
}

// Port 0: Fast DDS probes the domain's metatraffic ports of the first participants on that host.
Status AddPeer(const std::string& ip, fdds::DomainParticipantQos* qos) {
  eprosima::fastrtps::rtps::Locator_t loc;
  if (!eprosima::fastrtps::rtps::IPLocator::setIPv4(loc, ip) ||
      !eprosima::fastrtps::rtps::IPLocator::isIPv4(ip))
    return Status::InvalidArgument("--peers '" + ip + "' is not an IPv4 address");
  loc.port = 0;
  // The profile says CLIENT (of a discovery server); with peers, participants find each other.
  qos->wire_protocol().builtin.discovery_config.discoveryProtocol =
      eprosima::fastrtps::rtps::DiscoveryProtocol_t::SIMPLE;
  qos->wire_protocol().builtin.initialPeersList.push_back(loc);
  return Status::Ok();
}

}  // namespace

Result<int> ResolveDomain(int flag_value) {
  if (flag_value >= 0) {
    if (flag_value > 232)
      return Status::InvalidArgument("--domain " + std::to_string(flag_value) + " is outside 0..232");
    return flag_value;
  }
  if (const char* env = std::getenv("ATENA_DOMAIN_ID"); env != nullptr && *env != '\0')
    return ParseDomain(env, "$ATENA_DOMAIN_ID");
  return 0;
}

std::string ResolveProfilesFile(const std::string& flag_value) {
  if (!flag_value.empty()) return flag_value;
  if (const char* env = std::getenv("ATENA_DDS_PROFILES"); env != nullptr && *env != '\0') return env;
  return std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
}

Status CheckNodeOptions(const NodeOptions& options) {
  if (options.domain_id < 0 || options.domain_id > 232)
    return Status::InvalidArgument("DDS domain id " + std::to_string(options.domain_id) +
                                   " is outside 0..232");
  const bool multihost = options.participant_profile == "atena_multihost";
  if (options.participant_profile != "atena_loopback" && !multihost)
    return Status::InvalidArgument("unknown DDS profile '" + options.participant_profile +
                                   "' (expected atena_loopback or atena_multihost)");
  if (multihost && options.discovery_server.empty() == options.peers.empty())
    return Status::InvalidArgument(
        "the atena_multihost profile needs --discovery-server host:port or --peers IP,... (one of them)");
  if (!multihost && (!options.discovery_server.empty() || !options.peers.empty()))
    return Status::InvalidArgument(
        "--discovery-server and --peers are only used with --dds-profile atena_multihost");
  if (!options.security_dir.empty() && !options.discovery_server.empty())
    return Status::InvalidArgument(
        "--security with --discovery-server: Fast DDS 2.9's discovery server does not relay secured "
        "discovery (a secured server takes a GUID from its certificate and has no secure discovery "
        "endpoints; that came in Fast DDS 2.10); give the hosts with --peers instead");
  return Status::Ok();
}

Result<std::unique_ptr<Node>> Node::Create(const NodeOptions& options) {
  ATENA_RETURN_IF_ERROR(CheckNodeOptions(options));
  const bool multihost = options.participant_profile == "atena_multihost";
  const std::string file = ResolveProfilesFile(options.profiles_file);
  ATENA_RETURN_IF_ERROR(LoadProfiles(file));

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  // Secured on several hosts, datagrams must hold the authentication handshake (profiles.xml).
  const std::string profile = multihost && !options.security_dir.empty()
                                  ? std::string("atena_multihost_secured")
                                  : options.participant_profile;
  if (factory->get_participant_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK)
    return Status::NotFound("profile " + profile + " is missing from " + file);
  qos.name(options.name);
  if (multihost && !options.discovery_server.empty())
    ATENA_RETURN_IF_ERROR(AddDiscoveryServer(options.discovery_server, &qos));
  for (const std::string& peer : options.peers) ATENA_RETURN_IF_ERROR(AddPeer(peer, &qos));
  const bool secured = !options.security_dir.empty();
  if (secured) {
    ATENA_ASSIGN_OR_RETURN(auto files, FindSecurityFiles(options.security_dir, options.security_identity));
    ATENA_RETURN_IF_ERROR(ApplySecurity(files, &qos));
  }

  std::unique_ptr<Node> n(new Node());
  n->options_ = options;
  n->participant_ = factory->create_participant(options.domain_id, qos);
  if (n->participant_ == nullptr && secured)
    return Status::FailedPrecondition(
        "could not create a secured DDS participant as '" + options.security_identity + "' on domain " +
        std::to_string(options.domain_id) + " (a certificate, key or signed document under " +
        options.security_dir + " that the CA does not verify? Fast DDS logged why)");
  if (n->participant_ == nullptr)
    return Status::Unavailable("could not create a DDS participant on domain " +
                               std::to_string(options.domain_id));
  n->publisher_ = n->participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  n->subscriber_ = n->participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (n->publisher_ == nullptr || n->subscriber_ == nullptr)
    return Status::Internal("could not create the DDS publisher/subscriber");
  return n;
}

Result<fdds::Topic*> Node::GetTopic(const std::string& name, std::unique_ptr<fdds::TopicDataType> type) {
  std::lock_guard<std::mutex> lock(mu_);
  for (size_t i = 0; i < topic_names_.size(); ++i)
    if (topic_names_[i] == name) return topics_[i];
  fdds::TypeSupport ts(type.release());
  const std::string type_name = ts.get_type_name();
  if (participant_->find_type(type_name).empty() &&
      ts.register_type(participant_) != ReturnCode_t::RETCODE_OK)
    return Status::Internal("could not register DDS type " + type_name);
  fdds::Topic* t = participant_->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) return Status::Internal("could not create DDS topic " + name);
  topics_.push_back(t);
  topic_names_.push_back(name);
  return t;
}

Node::~Node() {
  if (participant_ == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& e : endpoints_) e->Close();  // readers and writers first (stops listener callbacks)
  }
  for (auto* t : topics_) participant_->delete_topic(t);
  if (publisher_ != nullptr) participant_->delete_publisher(publisher_);
  if (subscriber_ != nullptr) participant_->delete_subscriber(subscriber_);
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  endpoints_.clear();  // listener objects go only after their entities
}

}  // namespace atena::dds
