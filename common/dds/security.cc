#include "common/dds/security.h"

#include <fastrtps/config.h>

#include <cctype>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <filesystem>
#include <fstream>

namespace atena::dds {

namespace fs = std::filesystem;

namespace {

// The identity becomes a path component: only what make-pki.sh accepts as a name.
bool UsableName(const std::string& s) {
  if (s.empty() || s[0] == '.' || s[0] == '-' || s == "ca") return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-')) return false;
  return true;
}

Status CheckReadable(const fs::path& p, const std::string& what, const std::string& hint) {
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    return Status::NotFound("DDS security: " + what + " " + p.string() + " is missing (" + hint + ")");
  std::ifstream in(p, std::ios::binary);
  char c;
  if (!in || !in.get(c))
    return Status::IoError("DDS security: " + what + " " + p.string() + " cannot be read");
  return Status::Ok();
}

}  // namespace

Result<SecurityFiles> FindSecurityFiles(const std::string& dir, const std::string& identity) {
  if (!UsableName(identity))
    return Status::InvalidArgument("DDS security: '" + identity +
                                   "' is not a usable identity name (letters, digits, '.', '_', '-'); "
                                   "give the process an --id or --security-identity");
  std::error_code ec;
  const fs::path root = fs::absolute(dir, ec);
  if (ec || !fs::is_directory(root, ec))
    return Status::NotFound("DDS security: directory " + dir +
                            " is missing (make it with deploy/security/make-pki.sh DIR)");
  const std::string make = "deploy/security/make-pki.sh " + root.string();
  const fs::path id = root / identity;
  SecurityFiles f;
  f.identity_ca = (root / "ca" / "cert.pem").string();
  f.permissions_ca = f.identity_ca;
  f.governance = (root / "governance.p7s").string();
  f.certificate = (id / "cert.pem").string();
  f.private_key = (id / "key.pem").string();
  f.permissions = (id / "permissions.p7s").string();
  ATENA_RETURN_IF_ERROR(CheckReadable(f.identity_ca, "CA certificate", make));
  ATENA_RETURN_IF_ERROR(CheckReadable(f.governance, "signed governance", make));
  const std::string make_id = make + " ROLE:" + identity + ", or pick another --security-identity";
  ATENA_RETURN_IF_ERROR(CheckReadable(f.certificate, "identity certificate of '" + identity + "'", make_id));
  ATENA_RETURN_IF_ERROR(CheckReadable(f.private_key, "private key of '" + identity + "'", make_id));
  ATENA_RETURN_IF_ERROR(CheckReadable(f.permissions, "signed permissions of '" + identity + "'", make_id));
  return f;
}

Status ApplySecurity(const SecurityFiles& f, eprosima::fastdds::dds::DomainParticipantQos* qos) {
#if HAVE_SECURITY
  auto& props = qos->properties().properties();
  const auto set = [&](const std::string& name, const std::string& value) {
    for (auto& p : props)
      if (p.name() == name) {
        p.value() = value;
        return;
      }
    props.emplace_back(name, value);
  };
  const auto uri = [](const std::string& path) { return "file://" + path; };
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(f.identity_ca));
  set("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(f.certificate));
  set("dds.sec.auth.builtin.PKI-DH.private_key", uri(f.private_key));
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(f.permissions_ca));
  set("dds.sec.access.builtin.Access-Permissions.governance", uri(f.governance));
  set("dds.sec.access.builtin.Access-Permissions.permissions", uri(f.permissions));
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  return Status::Ok();
#else
  (void)f;
  (void)qos;
  return Status::Unavailable("DDS security was asked for, but this Fast DDS was built without it");
#endif
}

}  // namespace atena::dds
