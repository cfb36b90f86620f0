// DDS-Security for a participant: Fast DDS's built-in plugins (PKI-DH authentication,
// Access-Permissions, AES-GCM-GMAC crypto) configured from a directory that
// deploy/security/make-pki.sh writes:
//
//   DIR/ca/cert.pem                  identity CA and permissions CA (one CA signs both)
//   DIR/governance.p7s               the domain's rules, signed by the CA
//   DIR/IDENTITY/cert.pem, key.pem   the participant's identity
//   DIR/IDENTITY/permissions.p7s     what that identity may publish and subscribe, signed
//
// IDENTITY is the process's id (--id) unless --security-identity names another.
#pragma once

#include <string>

#include "common/core/status.h"

namespace eprosima::fastdds::dds {
class DomainParticipantQos;
}  // namespace eprosima::fastdds::dds

namespace atena::dds {

// Absolute paths of one identity's security files.
struct SecurityFiles {
  std::string identity_ca;
  std::string permissions_ca;
  std::string governance;
  std::string certificate;
  std::string private_key;
  std::string permissions;
};

// The files of `identity` under `dir`, each checked to be a readable regular file. Errors
// (InvalidArgument for a bad identity name, NotFound for a missing file, IoError for one that
// cannot be read) name the file and say how to make it.
Result<SecurityFiles> FindSecurityFiles(const std::string& dir, const std::string& identity);

// Sets the plugin properties on `qos`. With these set, Fast DDS refuses to create the
// participant when a plugin cannot load its files (a bad certificate, a signature the CA does
// not verify): a secured process never runs unsecured. Error when this Fast DDS was built
// without security (it would ignore the properties).
Status ApplySecurity(const SecurityFiles& files, eprosima::fastdds::dds::DomainParticipantQos* qos);

}  // namespace atena::dds
