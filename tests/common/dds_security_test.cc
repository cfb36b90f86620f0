// The checks a secured node makes before Fast DDS sees its files (common/dds/security.h): each
// missing or unusable piece is named, with what makes it; and the combinations Node refuses.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "common/dds/dds_channel.h"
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

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// The <publish> or <subscribe> element of a permissions document.
std::string Element(const std::string& xml, const std::string& tag) {
  const size_t a = xml.find("<" + tag + ">"), b = xml.find("</" + tag + ">");
  return a == std::string::npos || b == std::string::npos ? std::string() : xml.substr(a, b - a);
}

TEST_F(DdsSecurityTest, AnAgentPublishesAndReadsTheHouseMemoryAndTheLearnerDoesNot) {
  const std::string agent = Slurp(Pki() + "/agent-1/permissions.xml");
  EXPECT_NE(Element(agent, "publish").find("<topic>atena/house_memory</topic>"), std::string::npos) << agent;
  EXPECT_NE(Element(agent, "subscribe").find("<topic>atena/house_memory</topic>"), std::string::npos)
      << agent;
  // The signed document (clear-text S/MIME) is what Fast DDS reads.
  EXPECT_NE(Slurp(Pki() + "/agent-1/permissions.p7s").find("atena/house_memory"), std::string::npos);
  EXPECT_EQ(Slurp(Pki() + "/learner/permissions.xml").find("atena/house_memory"), std::string::npos);
  // Fast DDS's access control agrees: an agent creates both endpoints, the learner neither.
  NodeOptions o;
  o.domain_id = 219;
  o.security_dir = Pki();
  o.security_identity = "agent-1";
  auto a = Node::Create(o);
  ASSERT_TRUE(a.ok()) << a.message();
  auto w = DdsWriter<HouseMemoryMsg>::Create(a->get());
  EXPECT_TRUE(w.ok()) << w.message();
  auto r = DdsReader<HouseMemoryMsg>::Create(a->get());
  EXPECT_TRUE(r.ok()) << r.message();
  o.security_identity = "learner";
  auto l = Node::Create(o);
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_FALSE(DdsWriter<HouseMemoryMsg>::Create(l->get()).ok());
  EXPECT_FALSE(DdsReader<HouseMemoryMsg>::Create(l->get()).ok());
}

// A PKI made before a topic was granted (its agents' permissions without atena/house_memory, an
// identity not in the default set, one without a recorded role) gets the new grants when the
// script runs on it again without names, keeping every CA, certificate and key; a second run
// changes nothing of them either.
TEST_F(DdsSecurityTest, RunningTheScriptAgainRenewsOldPermissionsAndKeepsIdentities) {
  const std::string old = dir_->file("pki-old");
  const std::string script = std::string(ATENA_SOURCE_DIR) + "/deploy/security/make-pki.sh ";
  const std::string log = " >>" + dir_->file("make-pki-old.log") + " 2>&1";
  ASSERT_EQ(std::system((script + old + " agent-7 console:ann" + log).c_str()), 0);
  // As an older script left them: grants without the house memory (and a signature of them).
  for (const char* n : {"agent-7", "ann"}) {
    std::ofstream(old + "/" + n + "/permissions.xml")
        << "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<!-- " << n << ", role "
        << (n == std::string("ann") ? "console" : "agent") << " (deploy/security/make-pki.sh) -->\n"
        << "<publish><topics><topic>atena/status</topic></topics></publish>\n";
    std::ofstream(old + "/" + n + "/permissions.p7s") << "a stale signature\n";
  }
  std::filesystem::remove(old + "/ann/role");  // older layouts: the role only in permissions.xml
  auto files = [&] {
    std::string all;
    for (const char* f :
         {"ca/cert.pem", "ca/key.pem", "agent-7/cert.pem", "agent-7/key.pem", "ann/cert.pem", "ann/key.pem"})
      all += Slurp(old + "/" + f);
    return all;
  };
  const std::string identities = files();
  for (int run = 0; run < 2; ++run) {
    ASSERT_EQ(std::system((script + old + log).c_str()), 0) << Slurp(dir_->file("make-pki-old.log"));
    EXPECT_EQ(files(), identities) << "run " << run << ": the CA, a certificate or a key changed";
    const std::string a7 = Slurp(old + "/agent-7/permissions.xml");
    EXPECT_NE(Element(a7, "publish").find("atena/house_memory"), std::string::npos) << run << a7;
    EXPECT_NE(Element(a7, "subscribe").find("atena/house_memory"), std::string::npos) << run << a7;
    EXPECT_NE(Slurp(old + "/agent-7/permissions.p7s").find("atena/house_memory"), std::string::npos) << run;
    const std::string ann = Slurp(old + "/ann/permissions.xml");
    EXPECT_NE(ann.find("<topic>atena/label</topic>"), std::string::npos) << run << ann;
    EXPECT_EQ(ann.find("atena/house_memory"), std::string::npos) << run << ann;
    EXPECT_EQ(Slurp(old + "/ann/role"), "console\n");
  }
  // The renewed documents verify: a secured agent-7 joins and may write the house memory.
  NodeOptions o;
  o.domain_id = 219;
  o.security_dir = old;
  o.security_identity = "agent-7";
  auto n = Node::Create(o);
  ASSERT_TRUE(n.ok()) << n.message();
  EXPECT_TRUE(DdsWriter<HouseMemoryMsg>::Create(n->get()).ok());
}

}  // namespace
}  // namespace atena::dds
