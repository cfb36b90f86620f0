// One Fast DDS participant and the endpoints a process creates on it. Not a static: each process
// (or test) owns its node; the destructor deletes every reader and writer, then the topics, the
// publisher and subscriber, and only then the participant (so no shared-memory segment is left
// behind after a clean exit).
//
// QoS comes from the XML profiles (deploy/dds/profiles.xml), loaded before any entity is created.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class DataWriter;
class DataReader;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace atena::dds {

struct NodeOptions {
  // DDS domain (0–232). ResolveDomain() reads --domain / $ATENA_DOMAIN_ID.
  int domain_id = 0;
  // XML profiles file. "" = $ATENA_DDS_PROFILES, else <source tree>/deploy/dds/profiles.xml.
  std::string profiles_file;
  // Participant profile: "atena_loopback" (default, nothing leaves 127.0.0.1) or "atena_multihost".
  std::string participant_profile = "atena_loopback";
  // "host:port" of a Fast DDS discovery server (`fastdds discovery -i 0`); atena_multihost needs
  // it or `peers` (not both). Not with security: Fast DDS 2.9's server relays no secured discovery.
  std::string discovery_server;
  // atena_multihost without a server: IPv4 addresses announced to (simple discovery, unicast).
  std::vector<std::string> peers;
  std::string name = "atena";  // participant name (shows in discovery tools)
  // DDS-Security directory (deploy/security/make-pki.sh; common/dds/security.h). "" = unsecured.
  std::string security_dir;
  // The identity under security_dir this participant authenticates as (the process's id).
  std::string security_identity;
};

// Domain id from the flag when given (>= 0), else $ATENA_DOMAIN_ID, else 0. Errors name the
// offending value.
Result<int> ResolveDomain(int flag_value);
// The profiles file the node would load for `flag_value` ("" = default chain).
std::string ResolveProfilesFile(const std::string& flag_value);
// What Node::Create refuses before it touches Fast DDS (InvalidArgument): a domain outside 0..232,
// an unknown profile, multi-host discovery given wrongly, security with a discovery server. For
// mains to reject a bad flag before they load anything.
Status CheckNodeOptions(const NodeOptions& options);

// An endpoint owned by the node; deleted by the node before the participant.
class Endpoint {
 public:
  virtual ~Endpoint() = default;
  // Called by the node while the participant still exists: delete the DDS entity.
  virtual void Close() = 0;
};

class Node {
 public:
  static Result<std::unique_ptr<Node>> Create(const NodeOptions& options);
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // The topic `name` of `type` (registered once per type name). The node owns both.
  Result<eprosima::fastdds::dds::Topic*> GetTopic(
      const std::string& name, std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type);
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  eprosima::fastdds::dds::DomainParticipant* participant() const { return participant_; }
  // Takes ownership; the endpoint lives as long as the node.
  template <typename E>
  E* Adopt(std::unique_ptr<E> e) {
    E* raw = e.get();
    std::lock_guard<std::mutex> lock(mu_);
    endpoints_.push_back(std::move(e));
    return raw;
  }
  const NodeOptions& options() const { return options_; }

 private:
  Node() = default;
  NodeOptions options_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::vector<eprosima::fastdds::dds::Topic*> topics_;
  std::vector<std::string> topic_names_;
  std::mutex mu_;
  std::vector<std::unique_ptr<Endpoint>> endpoints_;
};

}  // namespace atena::dds
