// A network partition in the middle of an async run (the short ctest version of
// deploy/partition-test.sh): two network namespaces of the test's own joined by a veth, the
// discovery server, atena-learner and atena-oracle in one, an async atena-agent in the other, all
// with the atena_multihost profile, on a small generated world. Once the agent has navigated a
// few episodes every packet on the veth is dropped, both ways, in both namespaces (iptables), for
// a few seconds, then the link is given back. The agent must keep navigating through the cut and
// end with exit 0 and nothing left unacknowledged; the learner must have every episode once.
//
// Why not in one process: Fast DDS 2.9 exports test_UDPv4Transport's static
// test_UDPv4Transport_ShutdownAllNetwork (nm -DC libfastrtps.so), but the roles take their
// participants from dds::Node, which builds them from the XML profiles only, and the XML has no
// test transport; so the cut is made where deploy/partition-test.sh makes it. Skipped without
// root, ip or iptables.
//
// Two lengths: shorter than the participants' lease (Fast DDS's default 20 s: every match
// survives, DDS repairs the gap), and longer than it (a profile copy with a 2 s lease, so that an
// 8 s cut behaves like the 60 s cut of the script against the default lease: each side drops the
// other and rediscovers it after the cut).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "common/core/json_file.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena {
namespace {

using testing::Process;
using Clock = std::chrono::steady_clock;

// Enough episodes that the stream is still running when the cut lands, few enough that the
// learner catches up within the test's time. The predictions file grows a batch of episodes per
// fsync (group commit), so it can show 10 lines when ~100 are navigated: at 150 episodes the
// whole stream was sometimes done before the cut (navigated 150 before it, on a fast disk); at
// 600, 64-107 were before it and the rest during it.
constexpr int kEpisodes = 600;
// The cut comes once the agent has navigated this many.
constexpr int kCutAfter = 10;

// A small generated world whose val_unseen split has kEpisodes episodes (2 houses x 100 paths x 3
// instructions), and an untrained policy of the deployment's size (the Weights that cross the
// cut are the ~1.8 MB of a real run, not a toy's).
constexpr testing::WorldSize kWorld{2, 2, {4, 1, 100}, {2, 1, 2}};
static_assert(kWorld.r2r_unseen_episodes() == static_cast<size_t>(kEpisodes));

bool Run(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }

std::string SkipReason() {
  if (geteuid() != 0) return "needs root (ip netns, iptables)";
  if (!Run("command -v ip")) return "ip (iproute2) is not installed";
  if (!Run("command -v iptables")) return "iptables is not installed (deploy/install-deps.sh)";
  if (!Run("command -v fast-discovery-server"))
    return "fast-discovery-server is not installed (fastdds-tools)";
  return "";
}

// Two namespaces joined by a veth; removed when the object dies (after the processes in them,
// which are declared later and so destroyed first).
class NetnsPair {
 public:
  NetnsPair(const std::string& tag, int subnet) : a_("atena_" + tag + "_a"), b_("atena_" + tag + "_b") {
    va_ = "atena_" + tag + "a";
    vb_ = "atena_" + tag + "b";
    ip_a_ = "10.81." + std::to_string(subnet) + ".1";
    ip_b_ = "10.81." + std::to_string(subnet) + ".2";
    Remove();
    ok_ = Run("ip netns add " + a_) && Run("ip netns add " + b_) &&
          Run("ip link add " + va_ + " type veth peer name " + vb_) &&
          Run("ip link set " + va_ + " netns " + a_) && Run("ip link set " + vb_ + " netns " + b_) &&
          Run("ip -n " + a_ + " addr add " + ip_a_ + "/24 dev " + va_) &&
          Run("ip -n " + b_ + " addr add " + ip_b_ + "/24 dev " + vb_) &&
          Run("ip -n " + a_ + " link set lo up") && Run("ip -n " + b_ + " link set lo up") &&
          Run("ip -n " + a_ + " link set " + va_ + " up") && Run("ip -n " + b_ + " link set " + vb_ + " up");
  }
  ~NetnsPair() { Remove(); }
  bool ok() const { return ok_; }
  const std::string& a() const { return a_; }
  const std::string& b() const { return b_; }
  const std::string& ip_a() const { return ip_a_; }
  // Every packet on the veth dropped, both ways, in both namespaces (interfaces and routes stay:
  // a partition of the network, not a host's own link going down).
  bool Cut(bool on) {
    const std::string op = on ? " -I " : " -D ";
    bool ok = true;
    // The agent's side first: the cut starts with the first rule.
    for (const auto& [ns, dev] : {std::pair{b_, vb_}, std::pair{a_, va_}}) {
      ok = Run("ip netns exec " + ns + " iptables" + op + "OUTPUT -o " + dev + " -j DROP") && ok;
      ok = Run("ip netns exec " + ns + " iptables" + op + "INPUT -i " + dev + " -j DROP") && ok;
    }
    return ok;
  }

 private:
  void Remove() {
    Run("ip netns del " + a_);
    Run("ip netns del " + b_);
  }
  std::string a_, b_, va_, vb_, ip_a_, ip_b_;
  bool ok_ = false;
};

// Runs `fn` (which spawns a child) with this thread in namespace `ns`: a child inherits its
// parent thread's network namespace. No other thread of the test process is affected.
template <typename Fn>
bool InNetns(const std::string& ns, Fn fn) {
  const int self = open("/proc/self/ns/net", O_RDONLY | O_CLOEXEC);
  const int target = open(("/run/netns/" + ns).c_str(), O_RDONLY | O_CLOEXEC);
  bool ok = self >= 0 && target >= 0 && setns(target, CLONE_NEWNET) == 0;
  if (ok) ok = fn();
  if (self >= 0 && setns(self, CLONE_NEWNET) != 0) ok = false;
  if (self >= 0) close(self);
  if (target >= 0) close(target);
  return ok;
}

long Lines(const std::string& path) {
  std::ifstream in(path);
  long n = 0;
  for (std::string l; std::getline(in, l);) ++n;
  return n;
}

class PartitionProcessTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::MakeWorldAndCheckpoint(dir_->file("world"), dir_->file("policy.ckpt"), kWorld,
                                    testing::kDeploymentPolicy);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string File(const std::string& name) { return dir_->file(name); }

  // The deployment's profiles, with every participant's lease set to `lease_s` when > 0.
  static std::string Profiles(const std::string& name, int lease_s) {
    const std::string src = std::string(ATENA_SOURCE_DIR) + "/deploy/dds/profiles.xml";
    if (lease_s <= 0) return src;
    std::ifstream in(src);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string xml = ss.str();
    const std::string mark = "<leaseAnnouncement>";
    const std::string lease = "<leaseDuration><sec>" + std::to_string(lease_s) + "</sec></leaseDuration>";
    for (size_t p = xml.find(mark); p != std::string::npos;
         p = xml.find(mark, p + lease.size() + mark.size()))
      xml.insert(p, lease);
    dir_->write(name, xml);
    return File(name);
  }

  struct Outcome {
    int agent_rc = -1;
    long navigated_at_cut = -1, navigated_at_restore = -1;
    nlohmann::json agent, learner;
    std::string agent_log, learner_log;
  };

  // The run: the link cut once the agent has navigated kCutAfter episodes, for `cut_s` seconds.
  static Outcome PartitionedRun(const std::string& tag, int subnet, int domain, int lease_s, double cut_s) {
    Outcome o;
    NetnsPair net(tag, subnet);
    EXPECT_TRUE(net.ok()) << "could not create the namespaces for " << tag;
    if (!net.ok()) return o;
    const std::string profiles = Profiles(tag + "-profiles.xml", lease_s);
    const std::string ds = net.ip_a() + ":11811";
    auto env = [&](const std::string& role) {
      return std::vector<std::string>{"ATENA_DOMAIN_ID=" + std::to_string(domain),
                                      "ATENA_STATE_DIR=" + File(tag + "-state-" + role)};
    };
    const std::vector<std::string> mh{"--dds-profiles",     profiles, "--dds-profile", "atena_multihost",
                                      "--discovery-server", ds,       "--log-level",   "info"};
    auto with = [&](std::vector<std::string> a) {
      a.insert(a.end(), mh.begin(), mh.end());
      return a;
    };
    // The server's own binary (not the `fastdds discovery` Python wrapper, which a SIGKILL would
    // leave behind); Process runs names relative to the build's bin directory.
    const std::string server =
        std::filesystem::relative("/usr/bin/fast-discovery-server", ATENA_BIN_DIR).string();
    Process discovery, learner, oracle, agent;
    const std::string preds = File(tag + "-state-agent") + "/agent-agent-1/predictions.jsonl";
    const bool started = InNetns(net.a(), [&] {
      return discovery.Start(
                 server,
                 {"-i", "0", "-l", net.ip_a(), "-p", "11811", "-x", "atena_discovery_server@" + profiles},
                 File(tag + "-discovery.log")) &&
             learner.Start(
                 "atena-learner",
                 with({"--fresh", "--checkpoint", File("policy.ckpt"), "--summary", File(tag + "-l.json")}),
                 File(tag + "-l.log"), env("learner")) &&
             oracle.Start("atena-oracle",
                          with({"--world", File("world"), "--summary", File(tag + "-o.json")}),
                          File(tag + "-o.log"), env("oracle"));
    });
    EXPECT_TRUE(started) << "could not start the learner side in " << net.a();
    if (!started) return o;
    // The agent's drain is bounded by the test, not by its 120 s default: a trajectory whose ack
    // never comes fails the test in seconds.
    const bool agent_started = InNetns(net.b(), [&] {
      return agent.Start("atena-agent",
                         with({"--mode", "async", "--fresh", "--checkpoint", File("policy.ckpt"), "--world",
                               File("world"), "--max-episodes", std::to_string(kEpisodes), "--seed", "3",
                               "--drain-timeout", "20", "--summary", File(tag + "-a.json")}),
                         File(tag + "-a.log"), env("agent"));
    });
    EXPECT_TRUE(agent_started);
    if (!agent_started) return o;
    // The rest of the stream is navigated during the cut.
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (Lines(preds) < kCutAfter && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    EXPECT_TRUE(net.Cut(true)) << "iptables could not cut the link";
    o.navigated_at_cut = Lines(preds);
    std::this_thread::sleep_for(std::chrono::duration<double>(cut_s));
    o.navigated_at_restore = Lines(preds);
    EXPECT_TRUE(net.Cut(false)) << "iptables could not restore the link";
    o.agent_rc = agent.Wait(45);
    // The last labels (the oracle answers at once, each after its journal's fsync): until the
    // learner has logged none for 1.5 s, at most 30 s. A fixed second lost the tail on a busy disk.
    {
      auto count = [&] {
        const std::string log = learner.Output();
        long n = 0;
        for (size_t p = log.find("learner: label "); p != std::string::npos;
             p = log.find("learner: label ", p + 1))
          ++n;
        return n;
      };
      const auto give_up = Clock::now() + std::chrono::seconds(30);
      auto quiet_since = Clock::now();
      for (long last = count();
           Clock::now() < give_up && Clock::now() - quiet_since < std::chrono::milliseconds(1500);) {
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
        if (const long now = count(); now != last) {
          last = now;
          quiet_since = Clock::now();
        }
      }
    }
    EXPECT_EQ(learner.Stop(), 0) << learner.Output();
    EXPECT_EQ(oracle.Stop(), 0);
    discovery.Stop(5);
    o.agent_log = agent.Output();
    o.learner_log = learner.Output();
    if (auto j = ReadJsonFile(File(tag + "-a.json")); j.ok()) o.agent = *j;
    if (auto j = ReadJsonFile(File(tag + "-l.json")); j.ok()) o.learner = *j;
    return o;
  }

  static void ExpectNothingLost(const Outcome& o) {
    ASSERT_FALSE(o.agent.is_null()) << "no agent summary\n" << o.agent_log;
    ASSERT_FALSE(o.learner.is_null()) << "no learner summary\n" << o.learner_log;
    EXPECT_EQ(o.agent_rc, 0) << o.agent_log;
    // Async never waits: the agent navigated while nothing reached the learner.
    EXPECT_LT(o.navigated_at_cut, kEpisodes) << "the stream ended before the cut: the test proves nothing";
    EXPECT_GT(o.navigated_at_restore, o.navigated_at_cut) << "the agent stopped navigating during the cut";
    EXPECT_EQ(o.agent.value("episodes", -1), kEpisodes);
    EXPECT_EQ(o.agent.value("backlog_left", -1), 0) << "trajectories left unacknowledged\n" << o.agent_log;
    const auto& l = o.learner;
    EXPECT_EQ(l.value("received", -1), kEpisodes) << "every episode reaches the learner, once";
    EXPECT_EQ(l.value("self_labeled", 0) + l.value("human_answered", 0) + l.value("timeouts_self", 0) +
                  l.value("timeouts_skipped", 0),
              kEpisodes);
    EXPECT_EQ(l.value("human_requested", -1), l.value("human_answered", 0) + l.value("timeouts_self", 0) +
                                                  l.value("timeouts_skipped", 0) +
                                                  l.value("pending_human", 0))
        << "a label was lost";
    EXPECT_EQ(l.value("updates", -1),
              l.value("self_labeled", 0) + l.value("human_answered", 0) + l.value("timeouts_self", 0))
        << "an update was applied twice or not at all";
    std::printf(
        "[ partition ] navigated %ld before the cut, %ld during it; agent exit %d, unacknowledged %d, "
        "resent %d; learner received %d, duplicates %d\n",
        o.navigated_at_cut, o.navigated_at_restore - o.navigated_at_cut, o.agent_rc,
        o.agent.value("backlog_left", -1), o.agent.value("resent", -1), l.value("received", -1),
        l.value("duplicate_trajectories", -1));
  }

  static testing::TempDir* dir_;
};
testing::TempDir* PartitionProcessTest::dir_ = nullptr;

TEST_F(PartitionProcessTest, ACutShorterThanTheLeaseLosesNothing) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  ExpectNothingLost(PartitionedRun("ct1", 1, 174, 0, 4.0));
}

TEST_F(PartitionProcessTest, ACutLongerThanTheLeaseLosesNothing) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  ExpectNothingLost(PartitionedRun("ct2", 2, 175, 2, 8.0));
}

}  // namespace
}  // namespace atena
