// The configuration at the process level: every main's --print-config reads back to the same
// configuration, the exit convention (2 for a bad flag or configuration, 1 for a missing
// checkpoint), and the role option structs' defaults against the schema's.
#include <gtest/gtest.h>

#include "agent/agent_config.h"
#include "common/app/exit_codes.h"
#include "common/config/config_file.h"
#include "learner/learner_config.h"
#include "oracle_console/oracle_config.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

using testing::Process;

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class ConfigProcessTest : public ::testing::Test {
 protected:
  // Runs a binary to completion (no DDS traffic: these runs stop before the node or fail early).
  int Run(const std::string& bin, const std::vector<std::string>& args, std::string* output = nullptr) {
    Process p;
    const std::string log = dir_.file("run" + std::to_string(runs_++) + ".log");
    EXPECT_TRUE(p.Start(bin, args, log, {"ATENA_STATE_DIR=" + dir_.file("state"), "ATENA_DOMAIN_ID=155"}));
    const int code = p.Wait(60);
    if (output) *output = p.Output();
    return code;
  }
  std::string Config() const { return std::string(ATENA_SOURCE_DIR) + "/deploy/config/r2r.textproto"; }
  // The printed configuration without its comment line.
  static std::string Body(const std::string& printed) { return printed.substr(printed.find('\n') + 1); }
  testing::TempDir dir_;
  int runs_ = 0;
};

TEST_F(ConfigProcessTest, PrintConfigReadsBackTheSameInEveryMain) {
  for (const char* bin : {"atena-learner", "atena-agent", "atena-oracle", "atena-bench", "atena-console"}) {
    std::string first, second;
    std::vector<std::string> args{"--config", Config(), "--seed", "7", "--print-config"};
    if (std::string(bin) != "atena-learner") args.insert(args.end(), {"--world", "w"});  // a relative path
    ASSERT_EQ(Run(bin, args, &first), app::kExitOk) << bin << ": " << first;
    dir_.write(std::string(bin) + ".textproto", Body(first));
    ASSERT_EQ(Run(bin, {"--config", dir_.file(std::string(bin) + ".textproto"), "--print-config"}, &second),
              app::kExitOk)
        << bin << ": " << second;
    EXPECT_EQ(Body(first), Body(second)) << bin;
    proto::Deployment d;
    ASSERT_TRUE(config::ParseConfigText(Body(first), bin, &d, nullptr).ok()) << first;
    EXPECT_EQ(d.seed(), 7u) << bin;  // the flag over the file
    EXPECT_EQ(d.state_dir(), dir_.file("state")) << bin;
  }
}

TEST_F(ConfigProcessTest, TheLearnerPrintsTheR2RRecipe) {
  std::string out;
  ASSERT_EQ(Run("atena-learner", {"--config", Config(), "--print-config"}, &out), app::kExitOk) << out;
  proto::Deployment d;
  ASSERT_TRUE(config::ParseConfigText(Body(out), "printed", &d, nullptr).ok()) << out;
  EXPECT_EQ(d.learner().adaptation().lambda(), 0.75);
  EXPECT_EQ(d.learner().sampling().delta(), 0.3);
  EXPECT_EQ(d.learner().label_timeout_s(), 300);  // defaults are printed explicitly
  EXPECT_FALSE(d.has_agent());                    // only the sections the learner uses
  EXPECT_FALSE(d.has_data());
}

TEST_F(ConfigProcessTest, UsageErrorsExitTwoAndRuntimeErrorsOne) {
  std::string out;
  EXPECT_EQ(Run("atena-learner", {"--no-such-flag"}, &out), app::kExitUsage) << out;
  EXPECT_EQ(Run("atena-learner", {"--lambda", "abc"}, &out), app::kExitUsage) << out;
  EXPECT_TRUE(Contains(out, "--lambda")) << out;
  EXPECT_EQ(Run("atena-agent", {"--max-steps", "500", "--world", "w"}, &out), app::kExitUsage) << out;
  EXPECT_TRUE(Contains(out, "agent.max_steps")) << out;
  EXPECT_EQ(Run("atena-oracle", {"--print-config"}, &out), app::kExitUsage) << out;  // no dataset given
  dir_.write("bad.textproto", "seed: 1\nlearner {\n  adaptation { lamda: 0.5 }\n}\n");
  EXPECT_EQ(Run("atena-learner", {"--config", dir_.file("bad.textproto"), "--checkpoint", "x"}, &out),
            app::kExitUsage)
      << out;
  EXPECT_TRUE(Contains(out, dir_.file("bad.textproto") + ":3:")) << out;
  EXPECT_TRUE(Contains(out, "lamda")) << out;
  EXPECT_EQ(Run("atena-console", {"--grace", "-1"}, &out), app::kExitUsage) << out;
  EXPECT_TRUE(Contains(out, "--grace: console.grace_s: value -1 must be >= 0")) << out;
  EXPECT_EQ(Run("atena-console", {"--scripted"}, &out), app::kExitUsage) << out;  // no dataset
  EXPECT_EQ(Run("atena-learner", {}, &out), app::kExitUsage) << out;              // no checkpoint at all
  EXPECT_TRUE(Contains(out, "checkpoint")) << out;

  EXPECT_EQ(Run("atena-learner", {"--config", Config(), "--checkpoint", dir_.file("missing.ckpt")}, &out),
            app::kExitRuntime)
      << out;
  EXPECT_EQ(Run("atena-agent", {"--checkpoint", dir_.file("missing.ckpt"), "--world", "w"}, &out),
            app::kExitRuntime)
      << out;
  EXPECT_EQ(Run("atena-bench", {"--checkpoint", dir_.file("missing.ckpt"), "--world", "w"}, &out),
            app::kExitRuntime)
      << out;
  EXPECT_EQ(Run("atena-learner", {"--help"}, &out), app::kExitOk);
  EXPECT_TRUE(Contains(out, "Exit codes: 0 done")) << out;
}

// A value that only the whole configuration can judge (here: the multi-host profile without its
// discovery) is a usage error too: every process refuses it with 2, naming the flags to give,
// before it loads a checkpoint or data (the missing checkpoint below would be a runtime error, 1).
TEST_F(ConfigProcessTest, EveryProcessRefusesABadValueWithTwoBeforeAnyWork) {
  const std::vector<std::string> bad{"--dds-profile", "atena_multihost", "--checkpoint",
                                     dir_.file("missing.ckpt")};
  for (const char* bin : {"atena-agent", "atena-learner", "atena-oracle", "atena-console"}) {
    std::vector<std::string> args = bad;
    if (std::string(bin) == "atena-oracle" || std::string(bin) == "atena-console") args.resize(2);
    if (std::string(bin) != "atena-learner") args.insert(args.end(), {"--world", "w"});
    if (std::string(bin) == "atena-console") args.push_back("--scripted");
    std::string out;
    EXPECT_EQ(Run(bin, args, &out), app::kExitUsage) << bin << ": " << out;
    EXPECT_TRUE(Contains(out, "--peers")) << bin << ": " << out;
    EXPECT_TRUE(Contains(out, std::string(bin) + ": ")) << bin << ": " << out;
  }
}

TEST(ConfigDefaults, RoleOptionsEqualTheSchema) {
  proto::Deployment d;
  config::FillDefaults(&d);

  const LearnerOptions l = ToLearnerOptions(d.learner()), el;
  EXPECT_EQ(l.learner_id, el.learner_id);
  EXPECT_EQ(l.model_per_agent, el.model_per_agent);
  EXPECT_EQ(l.label_timeout_s, el.label_timeout_s);
  EXPECT_EQ(l.timeout_to_self, el.timeout_to_self);
  EXPECT_EQ(l.status_period_s, el.status_period_s);
  EXPECT_EQ(l.republish_after_s, el.republish_after_s);
  EXPECT_EQ(l.exit_after, el.exit_after);
  EXPECT_EQ(l.snapshot_every, el.snapshot_every);

  const AgentOptions a = ToAgentOptions(d.agent(), d.data()), ea;
  EXPECT_EQ(a.agent_id, ea.agent_id);
  EXPECT_EQ(a.model_id, ea.model_id);
  EXPECT_EQ(a.dataset, ea.dataset);
  EXPECT_EQ(a.sync, ea.sync);
  EXPECT_EQ(a.sync_timeout_s, ea.sync_timeout_s);
  EXPECT_EQ(a.status_period_s, ea.status_period_s);
  EXPECT_EQ(a.publish_timeout_s, ea.publish_timeout_s);
  EXPECT_EQ(a.max_backlog, ea.max_backlog);
  EXPECT_EQ(a.drain_timeout_s, ea.drain_timeout_s);

  const OracleServiceOptions o = ToOracleServiceOptions(d.oracle()), eo;
  EXPECT_EQ(o.labeler_id, eo.labeler_id);
  EXPECT_EQ(o.status_period_s, eo.status_period_s);
  EXPECT_EQ(o.journal_path, eo.journal_path);
  EXPECT_EQ(o.resend_s, eo.resend_s);
  EXPECT_EQ(o.grace_s, eo.grace_s);

  // The console's id and journal default to what only the main knows (its pid, the state
  // directory): the schema leaves them empty.
  const console::DeskOptions c = ToDeskOptions(d.console()), ec;
  EXPECT_EQ(c.grace_s, ec.grace_s);
  EXPECT_EQ(c.history, ec.history);
  EXPECT_EQ(c.resend_s, ec.resend_s);
  EXPECT_EQ(c.journal_path, ec.journal_path);
  EXPECT_TRUE(c.labeler_id.empty());
}

}  // namespace
}  // namespace atena
