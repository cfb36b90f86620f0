// The checks a secured node makes before Fast DDS sees its files (common/dds/security.h): each
// missing or unusable piece is named, with what makes it; and the combinations Node refuses.
#include <gtest/gtest.h>

#include <filesystem>

#include "common/dds/node.h"
#include "common/dds/security.h"
#include "tests/support/test_util.h"

namespace atena::dds {
namespace {

class DdsSecurityTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const std::string cmd = std::string(ATENA_SOURCE_DIR) + "/deploy/security/make-pki.sh " + Pki() +
                            " learner agent-1 >" + dir_->file("make-pki.log") + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Pki() { return dir_->file("pki"); }
  static testing::TempDir* dir_;
};
testing::TempDir* DdsSecurityTest::dir_ = nullptr;

TEST_F(DdsSecurityTest, FindsEveryFileOfAnIdentity) {
  auto f = FindSecurityFiles(Pki(), "agent-1");
  ASSERT_TRUE(f.ok()) << f.message();
  EXPECT_EQ(f->certificate, Pki() + "/agent-1/cert.pem");
  EXPECT_EQ(f->private_key, Pki() + "/agent-1/key.pem");
  EXPECT_EQ(f->permissions, Pki() + "/agent-1/permissions.p7s");
  EXPECT_EQ(f->identity_ca, Pki() + "/ca/cert.pem");
  EXPECT_EQ(f->governance, Pki() + "/governance.p7s");
  // The key is for the process alone.
  EXPECT_EQ(std::filesystem::status(f->private_key).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
}

TEST_F(DdsSecurityTest, NamesWhatIsMissing) {
  auto no_dir = FindSecurityFiles(dir_->file("nowhere"), "agent-1");
  ASSERT_FALSE(no_dir.ok());
  EXPECT_NE(no_dir.message().find("nowhere"), std::string::npos) << no_dir.message();
  EXPECT_NE(no_dir.message().find("make-pki.sh"), std::string::npos) << no_dir.message();

  auto no_id = FindSecurityFiles(Pki(), "agent-9");
  ASSERT_FALSE(no_id.ok());
  EXPECT_NE(no_id.message().find(Pki() + "/agent-9/cert.pem"), std::string::npos) << no_id.message();

  const std::string copy = dir_->file("pki-nokey");
  std::filesystem::copy(Pki(), copy, std::filesystem::copy_options::recursive);
  std::filesystem::remove(copy + "/agent-1/key.pem");
  auto no_key = FindSecurityFiles(copy, "agent-1");
  ASSERT_FALSE(no_key.ok());
  EXPECT_NE(no_key.message().find("private key of 'agent-1'"), std::string::npos) << no_key.message();
  EXPECT_NE(no_key.message().find(copy + "/agent-1/key.pem"), std::string::npos) << no_key.message();

  std::filesystem::remove(copy + "/governance.p7s");
  auto no_gov = FindSecurityFiles(copy, "agent-1");
  ASSERT_FALSE(no_gov.ok());
  EXPECT_NE(no_gov.message().find("governance"), std::string::npos) << no_gov.message();
}

TEST_F(DdsSecurityTest, RefusesIdentityNamesThatAreNotNames) {
  for (const char* bad : {"", "../ca", "ca", ".hidden", "-x", "a/b", "a b"}) {
    auto f = FindSecurityFiles(Pki(), bad);
    EXPECT_FALSE(f.ok()) << bad;
  }
}

TEST_F(DdsSecurityTest, NodeRefusesWhatCannotWork) {
  NodeOptions o;
  o.domain_id = 219;
  o.security_dir = Pki();
  o.security_identity = "agent-1";
  o.participant_profile = "atena_multihost";
  o.discovery_server = "127.0.0.1:11811";
  auto with_server = Node::Create(o);
  ASSERT_FALSE(with_server.ok());
  EXPECT_NE(with_server.message().find("--peers"), std::string::npos) << with_server.message();

  o.discovery_server.clear();
  o.participant_profile = "atena_loopback";
  o.security_identity = "nobody";
  auto unknown = Node::Create(o);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("nobody"), std::string::npos) << unknown.message();

  // A key that is not the certificate's: Fast DDS refuses it, so the node is not created at all.
  const std::string swapped = dir_->file("pki-swapped");
  std::filesystem::copy(Pki(), swapped, std::filesystem::copy_options::recursive);
  std::filesystem::copy_file(Pki() + "/learner/key.pem", swapped + "/agent-1/key.pem",
                             std::filesystem::copy_options::overwrite_existing);
  NodeOptions s;
  s.domain_id = 219;
  s.security_dir = swapped;
  s.security_identity = "agent-1";
  auto bad_key = Node::Create(s);
  ASSERT_FALSE(bad_key.ok());
  EXPECT_NE(bad_key.message().find("secured DDS participant"), std::string::npos) << bad_key.message();
}

}  // namespace
}  // namespace atena::dds
