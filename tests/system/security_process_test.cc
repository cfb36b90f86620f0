// DDS-Security end to end (authentication, access control and encryption of the service), with
// the PKI deploy/security/make-pki.sh makes:
//   - a secured sync run (learner, oracle, agent as processes) reproduces the plain one exactly;
//   - a participant without certificates matches no endpoint of a secured one: nothing it
//     publishes arrives, nothing of the service reaches it;
//   - an agent's certificate cannot publish Weights or Labels, nor borrow another role's
//     permissions, and the learner's and agent's counters show nothing of it applied; a client
//     with that certificate but no access control plugin is never matched;
//   - on the wire (raw capture on lo), neither an instruction text nor weight values are in clear
//     when secured, and both are when not (so the check can fail).
// Every test runs on its own DDS domain (210-219).
#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "common/checkpoint/checkpoint.h"
#include "common/core/json_file.h"
#include "common/dds/dds_channel.h"
#include "common/nav/dataset.h"
#include "learner/learner_state.h"
#include "tests/support/loopback_capture.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::Process;
namespace fdds = eprosima::fastdds::dds;

class SecurityProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeWorldAndCheckpoint(World(), Ckpt());
    ASSERT_EQ(MakePki(Pki(), ""), 0);
  }
  static void TearDownTestSuite() { delete dir_; }

  static int MakePki(const std::string& dir, const std::string& names) {
    const std::string cmd = std::string(ATENA_SOURCE_DIR) + "/deploy/security/make-pki.sh " + dir + " " +
                            names + " >" + dir_->file("make-pki.log") + " 2>&1";
    return std::system(cmd.c_str());
  }
  static std::string World() { return dir_->file("world"); }
  static std::string Ckpt() { return dir_->file("policy.ckpt"); }
  static std::string Pki() { return dir_->file("pki"); }
  static std::string File(const std::string& name) { return dir_->file(name); }
  static std::vector<std::string> Env(int domain) {
    return {"ATENA_DOMAIN_ID=" + std::to_string(domain),
            "ATENA_STATE_DIR=" + File("state-" + std::to_string(domain))};
  }
  static std::vector<std::string> Secured(std::vector<std::string> a, bool on = true) {
    if (on) a.insert(a.end(), {"--security", Pki()});
    return a;
  }
  static std::vector<std::string> LearnerArgs(const std::string& tag) {
    return {"--checkpoint", Ckpt(),
            "--summary",    File(tag + "_l.json"),
            "--state",      File(tag + "_l.state"),
            "--log-level",  "warn",
            "--delta",      "0.9",
            "--lr-human",   "1e-3",
            "--lr-self",    "1e-4"};
  }
  static std::vector<std::string> OracleArgs(const std::string& tag) {
    return {"--world", World(), "--summary", File(tag + "_o.json"), "--log-level", "warn"};
  }
  static std::vector<std::string> AgentArgs(const std::string& tag, int episodes) {
    return {"--checkpoint",   Ckpt(),
            "--world",        World(),
            "--id",           "agent-1",
            "--max-episodes", std::to_string(episodes),
            "--summary",      File(tag + "_a.json"),
            "--predictions",  File(tag + "_p.json"),
            "--seed",         "3",
            "--log-level",    "warn",
            "--wait-learner", "60"};
  }
  // One sync run of learner + oracle + agent; false (with the logs) when a process failed.
  static ::testing::AssertionResult Run(const std::string& tag, int domain, bool secured, int episodes) {
    Process learner, oracle, agent;
    if (!learner.Start("atena-learner", Secured(LearnerArgs(tag), secured), File(tag + "_l.log"),
                       Env(domain)) ||
        !oracle.Start("atena-oracle", Secured(OracleArgs(tag), secured), File(tag + "_o.log"), Env(domain)) ||
        !agent.Start("atena-agent", Secured(AgentArgs(tag, episodes), secured), File(tag + "_a.log"),
                     Env(domain)))
      return ::testing::AssertionFailure() << "could not start the processes";
    const int a = agent.Wait(300), l = learner.Stop(), o = oracle.Stop();
    if (a != 0 || l != 0 || o != 0)
      return ::testing::AssertionFailure()
             << "agent " << a << ": " << agent.Output() << "\nlearner " << l << ": " << learner.Output()
             << "\noracle " << o << ": " << oracle.Output();
    return ::testing::AssertionSuccess();
  }
  static nlohmann::json Json(const std::string& path) {
    auto j = ReadJsonFile(path);
    EXPECT_TRUE(j.ok()) << j.message();
    return j.ok() ? *j : nlohmann::json::object();
  }
  static std::string Slurp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  static dds::NodeOptions Options(int domain, const std::string& identity) {
    dds::NodeOptions o;
    o.domain_id = domain;
    if (!identity.empty()) {
      o.security_dir = Pki();
      o.security_identity = identity;
    }
    return o;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* SecurityProcessTest::dir_ = nullptr;

template <typename P>
bool WaitFor(P pred, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

TEST_F(SecurityProcessTest, SecuredSyncRunReproducesThePlainOne) {
  ASSERT_TRUE(Run("plain", 210, false, 20));
  ASSERT_TRUE(Run("secure", 211, true, 20));
  const auto pa = Json(File("plain_a.json")), sa = Json(File("secure_a.json"));
  const auto pl = Json(File("plain_l.json")), sl = Json(File("secure_l.json"));
  ASSERT_EQ(sa["episodes"], 20);
  EXPECT_EQ(Slurp(File("secure_p.json")), Slurp(File("plain_p.json")));  // same predictions, byte for byte
  for (const char* m : {"tl", "ne", "sr", "osr", "spl"})
    EXPECT_EQ(sa["metrics"][m].get<double>(), pa["metrics"][m].get<double>()) << m;
  for (const char* c : {"updates", "self_labeled", "human_requested", "human_answered", "version"})
    EXPECT_EQ(sl[c], pl[c]) << c;
  EXPECT_GT(sl["updates"].get<int>(), 0);
  EXPECT_EQ(sa["weights_applied"], pa["weights_applied"]);
  EXPECT_EQ(sa["final_version"], pa["final_version"]);
  // The adapted weights themselves, to the last bit.
  auto ps = LoadLearnerState(File("plain_l.state")), ss = LoadLearnerState(File("secure_l.state"));
  ASSERT_TRUE(ps.ok()) << ps.message();
  ASSERT_TRUE(ss.ok()) << ss.message();
  const auto pv = ps->policy.policy->params().FlattenValues(),
             sv = ss->policy.policy->params().FlattenValues();
  ASSERT_EQ(pv.size(), sv.size());
  EXPECT_TRUE(pv == sv);
  auto base = LoadCheckpoint(Ckpt());
  ASSERT_TRUE(base.ok());
  EXPECT_FALSE(base->policy->params().FlattenValues() == sv);  // they did adapt
}

// Counts the remote participants a participant hears of.
struct DiscoveryCounter : fdds::DomainParticipantListener {
  std::atomic<int> discovered{0};
  void on_participant_discovery(fdds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    if (info.status == eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERED_PARTICIPANT)
      ++discovered;
  }
};

TEST_F(SecurityProcessTest, ParticipantWithoutCertificatesMatchesNothing) {
  const int domain = 212;
  Process learner;
  ASSERT_TRUE(
      learner.Start("atena-learner", Secured(LearnerArgs("nocert")), File("nocert_l.log"), Env(domain)));
  auto plain = dds::Node::Create(Options(domain, ""));
  ASSERT_TRUE(plain.ok()) << plain.message();
  DiscoveryCounter heard;
  (*plain)->participant()->set_listener(&heard, fdds::StatusMask::none());
  auto tw = dds::DdsWriter<TrajectoryMsg>::Create(plain->get());
  auto lw = dds::DdsWriter<LabelMsg>::Create(plain->get());
  auto sr = dds::DdsReader<StatusMsg>::Create(plain->get());
  auto wr = dds::DdsReader<WeightsMsg>::Create(plain->get());
  for (const Status& s : {tw.status(), lw.status(), sr.status(), wr.status()})
    ASSERT_TRUE(s.ok()) << s.message();

  // The control: an authenticated participant hears the learner's status within seconds.
  auto secure = dds::Node::Create(Options(domain, "agent-2"));
  ASSERT_TRUE(secure.ok()) << secure.message();
  auto ctrl = dds::DdsReader<StatusMsg>::Create(secure->get());
  ASSERT_TRUE(ctrl.ok()) << ctrl.message();
  ASSERT_TRUE(WaitFor([&] { return (*ctrl)->matched() > 0 && (*ctrl)->TryTake().has_value(); }, 30))
      << learner.Output();

  TrajectoryMsg t;
  t.agent_id = "intruder";
  t.model_id = kSharedModelId;
  t.episode_uid = 1;
  LabelMsg label;
  label.labeler_id = "intruder";
  label.agent_id = "agent-1";
  label.episode_uid = 1;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  int status_samples = 0, weights_samples = 0;
  while (std::chrono::steady_clock::now() < end) {
    EXPECT_TRUE((*tw)->Write(t).ok());
    EXPECT_TRUE((*lw)->Write(label).ok());
    while ((*sr)->TryTake()) ++status_samples;
    while ((*wr)->TryTake()) ++weights_samples;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ((*tw)->matched(), 0);
  EXPECT_EQ((*lw)->matched(), 0);
  EXPECT_EQ((*sr)->matched(), 0);
  EXPECT_EQ((*wr)->matched(), 0);
  EXPECT_EQ(status_samples, 0);   // the learner publishes status every second
  EXPECT_EQ(weights_samples, 0);  // and its version 0 at start
  // SPDP (participant announcements) is in clear by the DDS-Security standard: the plain
  // participant may hear that secured ones exist, but no endpoint of theirs.
  std::printf("plain participant heard of %d participants (SPDP is never protected)\n",
              heard.discovered.load());
  (*plain)->participant()->set_listener(nullptr);
  ASSERT_EQ(learner.Stop(), 0) << learner.Output();
  const auto l = Json(File("nocert_l.json"));
  EXPECT_EQ(l["received"], 0);
  EXPECT_EQ(l["decode_rejected"], 0);
  EXPECT_EQ(l["labels_rejected"], 0);
  EXPECT_EQ(l["labels_unmatched"], 0);
}

TEST_F(SecurityProcessTest, AgentCertificateCannotPublishWeightsOrLabels) {
  const int domain = 213;
  // Its own writers are refused by its own access control plugin (the permissions are signed:
  // an agent cannot give itself more).
  {
    auto rogue = dds::Node::Create(Options(domain, "agent-2"));
    ASSERT_TRUE(rogue.ok()) << rogue.message();
    auto ww = dds::DdsWriter<WeightsMsg>::Create(rogue->get());
    EXPECT_FALSE(ww.ok());
    auto lw = dds::DdsWriter<LabelMsg>::Create(rogue->get());
    EXPECT_FALSE(lw.ok());
    auto law = dds::DdsWriter<LabelAckMsg>::Create(rogue->get());
    EXPECT_FALSE(law.ok());
    auto lrr = dds::DdsReader<LabelRequestMsg>::Create(rogue->get());  // nor read what the consoles read
    EXPECT_FALSE(lrr.ok());
    auto tw = dds::DdsWriter<TrajectoryMsg>::Create(rogue->get());  // what an agent may do, it can
    EXPECT_TRUE(tw.ok()) << tw.message();
    auto hw = dds::DdsWriter<HouseMemoryMsg>::Create(rogue->get());  // the agents' shared house memory
    EXPECT_TRUE(hw.ok()) << hw.message();
    auto hr = dds::DdsReader<HouseMemoryMsg>::Create(rogue->get());
    EXPECT_TRUE(hr.ok()) << hr.message();
  }
  // Borrowing the learner's permissions: they name another subject, so the participant is refused.
  const std::string borrowed = File("pki-borrowed");
  std::filesystem::copy(Pki(), borrowed, std::filesystem::copy_options::recursive);
  std::filesystem::copy_file(Pki() + "/learner/permissions.p7s", borrowed + "/agent-2/permissions.p7s",
                             std::filesystem::copy_options::overwrite_existing);
  {
    dds::NodeOptions o = Options(domain, "agent-2");
    o.security_dir = borrowed;
    auto n = dds::Node::Create(o);
    EXPECT_FALSE(n.ok());
    if (!n.ok()) {
      EXPECT_NE(n.message().find("secured DDS participant"), std::string::npos) << n.message();
    }
  }
  // Permissions for the learner's role signed by another CA (someone's own make-pki.sh run).
  const std::string other = File("pki-other");
  ASSERT_EQ(MakePki(other, "learner:agent-2"), 0);
  std::filesystem::copy_file(other + "/agent-2/permissions.p7s", borrowed + "/agent-2/permissions.p7s",
                             std::filesystem::copy_options::overwrite_existing);
  {
    dds::NodeOptions o = Options(domain, "agent-2");
    o.security_dir = borrowed;
    EXPECT_FALSE(dds::Node::Create(o).ok());
  }

  // While a secured run goes on, the rogue tries again, and the counters show none of it.
  Process learner, oracle, agent;
  ASSERT_TRUE(
      learner.Start("atena-learner", Secured(LearnerArgs("rogue")), File("rogue_l.log"), Env(domain)));
  ASSERT_TRUE(oracle.Start("atena-oracle", Secured(OracleArgs("rogue")), File("rogue_o.log"), Env(domain)));
  ASSERT_TRUE(agent.Start("atena-agent", Secured(AgentArgs("rogue", 10)), File("rogue_a.log"), Env(domain)));
  {
    auto rogue = dds::Node::Create(Options(domain, "agent-2"));
    ASSERT_TRUE(rogue.ok()) << rogue.message();
    EXPECT_FALSE(dds::DdsWriter<WeightsMsg>::Create(rogue->get()).ok());
    EXPECT_FALSE(dds::DdsWriter<LabelMsg>::Create(rogue->get()).ok());
    ASSERT_EQ(agent.Wait(300), 0) << agent.Output();
  }
  ASSERT_EQ(learner.Stop(), 0) << learner.Output();
  ASSERT_EQ(oracle.Stop(), 0) << oracle.Output();
  const auto a = Json(File("rogue_a.json")), l = Json(File("rogue_l.json"));
  EXPECT_EQ(a["episodes"], 10);
  EXPECT_EQ(a["weights_applied"].get<int>(), l["updates"].get<int>() + 1);  // only the learner's
  EXPECT_EQ(a["final_version"], l["version"]);
  EXPECT_EQ(l["labels_rejected"], 0);
  EXPECT_EQ(l["labels_unmatched"], 0);
  EXPECT_EQ(l["labels_dropped"], 0);
  for (const auto& [id, per] : l["labelers"].items()) EXPECT_EQ(id, "oracle");
  EXPECT_EQ(l["human_answered"], l["human_requested"]);
}

// A modified client: an agent's valid certificate, but no access control plugin (so nothing local
// stops it from creating a Weights writer). The secured participants check its permissions on
// join, find none, and never match it: its Weights reach no agent.
TEST_F(SecurityProcessTest, AgentCertificateWithoutAccessControlIsNotMatched) {
  const int domain = 217;
  Process learner;
  ASSERT_TRUE(learner.Start("atena-learner", Secured(LearnerArgs("noac")), File("noac_l.log"), Env(domain)));
  auto agent = dds::Node::Create(Options(domain, "agent-3"));  // loads the profiles too
  ASSERT_TRUE(agent.ok()) << agent.message();
  auto wr = dds::DdsReader<WeightsMsg>::Create(agent->get());
  ASSERT_TRUE(wr.ok()) << wr.message();

  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos;
  ASSERT_EQ(factory->get_participant_qos_from_profile("atena_loopback", qos),
            eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  auto& props = qos.properties().properties();
  const std::string id = Pki() + "/agent-2/";
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", "file://" + Pki() + "/ca/cert.pem");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", "file://" + id + "cert.pem");
  props.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", "file://" + id + "key.pem");
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  fdds::DomainParticipant* rogue = factory->create_participant(domain, qos);
  ASSERT_NE(rogue, nullptr);
  fdds::TypeSupport ts(new wire::WeightsPubSubType());
  ASSERT_EQ(ts.register_type(rogue), eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK);
  fdds::Topic* topic = rogue->create_topic("atena/weights", ts.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::Publisher* pub = rogue->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  ASSERT_NE(topic, nullptr);
  ASSERT_NE(pub, nullptr);
  fdds::DataWriter* w = pub->create_datawriter_with_profile(topic, "atena_weights_writer");
  ASSERT_NE(w, nullptr);  // locally, nothing refuses it

  // The control: the agent matches the learner's Weights writer.
  ASSERT_TRUE(WaitFor([&] { return (*wr)->matched() > 0; }, 30)) << learner.Output();
  wire::Weights fake;
  fake.schema_version(2);
  fake.model_id(kSharedModelId);
  fake.learner_id("rogue");
  fake.epoch(~0ull);
  fake.parts(1);
  int rogue_matched = 0, from_rogue = 0, from_learner = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < end) {
    fake.version(fake.version() + 1);
    w->write(&fake, eprosima::fastrtps::rtps::InstanceHandle_t());
    eprosima::fastdds::dds::PublicationMatchedStatus st;
    w->get_publication_matched_status(st);
    rogue_matched = std::max(rogue_matched, st.current_count);
    while (auto r = (*wr)->TryTake())
      if (r->ok()) ++((*r)->value.learner_id == "rogue" ? from_rogue : from_learner);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(rogue_matched, 0);
  EXPECT_EQ((*wr)->matched(), 1);  // the learner only
  EXPECT_EQ(from_rogue, 0);
  EXPECT_EQ((*wr)->rejected(), 0);  // nothing of it even reached the decoder
  EXPECT_GT(from_learner, 0);       // its version 0
  pub->delete_datawriter(w);
  rogue->delete_publisher(pub);
  rogue->delete_topic(topic);
  factory->delete_participant(rogue);
  ASSERT_EQ(learner.Stop(), 0) << learner.Output();
}

// The instruction texts of the split the agent navigates, and runs of four weight values of the
// checkpoint (version 0 is published as is); runs with a zero or a repeat are skipped (they could
// match by chance).
struct Secrets {
  std::vector<std::string> instructions;
  std::vector<std::string> weight_runs;
};
Secrets SecretsOf(const std::string& world, const std::string& ckpt) {
  Secrets s;
  auto ds = LoadDataset(WorldSpec(world, Task::kR2R, {"val_unseen"}));
  EXPECT_TRUE(ds.ok());
  if (ds.ok())
    for (const auto& e : ds->split("val_unseen")->episodes) s.instructions.push_back(e.instruction);
  auto loaded = LoadCheckpoint(ckpt);
  EXPECT_TRUE(loaded.ok());
  if (!loaded.ok()) return s;
  const auto v = loaded->policy->params().FlattenValues();
  const Eigen::Index step = std::max<Eigen::Index>(v.size() / 64, 4);
  for (Eigen::Index i = 0; i + 4 <= v.size(); i += step) {
    const float r[4] = {v[i], v[i + 1], v[i + 2], v[i + 3]};
    if (r[0] == 0 || r[1] == 0 || r[2] == 0 || r[3] == 0 || r[0] == r[1] || r[1] == r[2] || r[2] == r[3])
      continue;
    s.weight_runs.emplace_back(reinterpret_cast<const char*>(r), sizeof(r));
  }
  return s;
}

struct Found {
  int instructions = 0, weight_runs = 0;
};
Found Search(const std::string& bytes, const Secrets& s) {
  Found f;
  for (const auto& t : s.instructions) f.instructions += bytes.find(t) != std::string::npos;
  for (const auto& w : s.weight_runs) f.weight_runs += bytes.find(w) != std::string::npos;
  return f;
}

TEST_F(SecurityProcessTest, NothingInClearOnTheWire) {
  const Secrets secrets = SecretsOf(World(), Ckpt());
  ASSERT_GT(secrets.instructions.size(), 0u);
  ASSERT_GT(secrets.weight_runs.size(), 8u);
  // The default profile (atena_loopback) is UDP only, so every sample crosses lo.
  Found plain, secure;
  long plain_datagrams = 0, secure_datagrams = 0;
  for (bool secured : {false, true}) {
    const int domain = secured ? 215 : 214;
    testing::LoopbackCapture cap(domain);
    const std::string why = cap.Open();
    if (!why.empty()) GTEST_SKIP() << "cannot capture on lo (" << why << "); run as root or with CAP_NET_RAW";
    ASSERT_TRUE(Run(secured ? "wire_s" : "wire_p", domain, secured, 5));
    cap.Stop();
    (secured ? secure : plain) = Search(cap.bytes(), secrets);
    (secured ? secure_datagrams : plain_datagrams) = cap.datagrams();
  }
  std::printf(
      "plain: %ld datagrams, %d instructions and %d of %zu weight runs in clear; secured: %ld datagrams, "
      "%d and %d\n",
      plain_datagrams, plain.instructions, plain.weight_runs, secrets.weight_runs.size(), secure_datagrams,
      secure.instructions, secure.weight_runs);
  // The check sees them when they are there...
  EXPECT_GT(plain.instructions, 0);
  EXPECT_GT(plain.weight_runs, static_cast<int>(secrets.weight_runs.size()) / 2);
  // ...and secured, nothing.
  EXPECT_GT(secure_datagrams, 0);
  EXPECT_EQ(secure.instructions, 0);
  EXPECT_EQ(secure.weight_runs, 0);
}

}  // namespace
}  // namespace atena
