// The deployment configuration: loading a text-proto file (errors name file, line and field),
// the schema's range checks, flags over the file, --print-config's round trip, and the schema's
// defaults against the C++ option structs' (so the two cannot drift).
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include "common/config/config_file.h"
#include "common/config/config_flags.h"
#include "common/config/convert.h"
#include "common/config/state_dir.h"
#include "common/config/validate.h"
#include "common/nav/experiment.h"
#include "tests/support/test_util.h"
#include "tests/support/test_world.h"

namespace atena::config {
namespace {

using google::protobuf::util::MessageDifferencer;

bool Contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Parses `argv` (without the program name) with the table's flags.
struct Cli {
  CLI::App app{"test"};
  ConfigFlags flags;
  explicit Cli(const FlagTable& table) { EXPECT_TRUE(flags.Register(app, table).ok()); }
  Result<proto::Deployment> Run(std::vector<std::string> args) {
    args.insert(args.begin(), "prog");
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    app.parse(static_cast<int>(argv.size()), argv.data());
    return flags.Resolve();
  }
};

const FlagTable kTable = Concat({{{"--checkpoint", "learner.checkpoint", "Policy"},
                                  {"--method", "learner.adaptation.method", "Method"},
                                  {"--seed", "seed", "Seed"},
                                  {"--methods", "bench.methods", "Methods"},
                                  {"--sweep-lambda", "bench.sweep_lambda", "λ values"},
                                  {"--model-per-agent", "learner.model_per_agent", "One model per agent"}},
                                 AdaptFlagRows(),
                                 DataFlagRows()});

TEST(ConfigFile, TheDeploymentFilesLoadAsWritten) {
  const std::string dir = std::string(ATENA_SOURCE_DIR) + "/deploy/config/";
  proto::Deployment r2r, rev;
  Origins origins;
  ASSERT_TRUE(LoadConfigFile(dir + "r2r.textproto", &r2r, &origins).ok());
  ASSERT_TRUE(LoadConfigFile(dir + "reverie.textproto", &rev, nullptr).ok());
  EXPECT_EQ(r2r.data().task(), proto::Data::R2R);
  EXPECT_EQ(r2r.learner().adaptation().lambda(), 0.75);
  EXPECT_EQ(r2r.learner().adaptation().gamma(), 0.1);
  EXPECT_EQ(r2r.learner().sampling().delta(), 0.3);
  EXPECT_EQ(rev.data().task(), proto::Data::REVERIE);
  EXPECT_EQ(rev.learner().adaptation().lambda(), 0.5);
  EXPECT_EQ(rev.learner().sampling().delta(), 0.1);
  // Origins give the line of each value the file sets, and nothing for what it leaves out.
  ASSERT_TRUE(origins.count("learner.sampling.delta"));
  EXPECT_TRUE(Contains(origins["learner.sampling.delta"], "r2r.textproto:"));
  EXPECT_FALSE(origins.count("learner.label_timeout_s"));
  for (const auto* d : {&r2r, &rev}) {
    proto::Deployment full = *d;
    FillDefaults(&full);
    EXPECT_TRUE(ValidateRanges(full, {}).ok());
  }
}

TEST(ConfigFile, OriginsNameTheLine) {
  Origins origins;
  proto::Deployment d;
  ASSERT_TRUE(ParseConfigText(
                  "seed: 4\nlearner {\n  adaptation {\n    lambda: 0.2\n  }\n}\nbench { seeds: [1, 2] }\n",
                  "x.textproto", &d, &origins)
                  .ok());
  EXPECT_EQ(origins["seed"], "x.textproto:1");
  EXPECT_EQ(origins["learner.adaptation.lambda"], "x.textproto:4");
  EXPECT_EQ(origins["bench.seeds[1]"], "x.textproto:7");
}

TEST(ConfigFile, ParseErrorsNameFileLineAndField) {
  proto::Deployment d;
  struct Case {
    const char* text;
    const char* line;
    const char* field;
  } cases[] = {
      {"seed: 1\nlearner {\n  adaptation { lamda: 0.5 }\n}\n", "bad.textproto:3:", "lamda"},  // unknown field
      {"seed: 1\nlearner {\n  adaptation {\n    lambda: \"abc\"\n  }\n}\n",
       "bad.textproto:4:", "lambda"},                                                    // type
      {"learner {\n  adaptation { method: SMART }\n}\n", "bad.textproto:2:", "method"},  // enum name
      {"agent { max_steps: 1.5 }\n", "bad.textproto:1:", "max_steps"},                   // int from a double
      {"\n\nagent { max_steps: 99999999999 }\n", "bad.textproto:3:", "max_steps"},       // int32 overflow
      {"seed: 1\nseed: 2\n", "bad.textproto:2:", "seed"},                                // given twice
  };
  for (const auto& c : cases) {
    const Status st = ParseConfigText(c.text, "bad.textproto", &d, nullptr);
    ASSERT_FALSE(st.ok()) << c.text;
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_TRUE(Contains(st.message(), c.line)) << st.message();
    EXPECT_TRUE(Contains(st.message(), c.field)) << st.message();
  }
}

TEST(ConfigFile, OutOfRangeValuesAreRefusedWithTheirLine) {
  testing::TempDir dir;
  dir.write("c.textproto", "seed: 1\nlearner {\n  adaptation {\n    lambda: 1.5\n  }\n}\n");
  proto::Deployment d;
  Origins origins;
  ASSERT_TRUE(LoadConfigFile(dir.file("c.textproto"), &d, &origins).ok());
  const Status st = ValidateRanges(d, origins);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(st.message(), dir.file("c.textproto") + ":4: learner.adaptation.lambda: value 1.5 must be <= 1");

  // Every kind of bound, and a non-finite value; repeated elements name their index.
  struct Case {
    const char* text;
    const char* message;
  } cases[] = {
      {"agent { max_steps: 0 }", "agent.max_steps: value 0 must be >= 1"},
      {"agent { sync_timeout_s: 0 }", "agent.sync_timeout_s: value 0 must be > 0"},
      {"learner { adaptation { fstta_ema: 1 } }", "learner.adaptation.fstta_ema: value 1 must be < 1"},
      {"learner { sampling { delta: inf } }", "learner.sampling.delta: value inf must be a finite number"},
      // NaN compares false with every bound: refused as non-finite (the config fuzzer's input).
      {"learner { gold_rate: nan }", "learner.gold_rate: value nan must be a finite number"},
      {"learner { id: \"\" }", "learner.id: value \"\" must not be empty"},
      {"bench { sweep_lambda: [0.5, 2] }", "bench.sweep_lambda[1]: value 2 must be <= 1"},
      {"dds { domain: 233 }", "dds.domain: value 233 must be <= 232"},
  };
  for (const auto& c : cases) {
    Origins o;
    ASSERT_TRUE(ParseConfigText(c.text, "r.textproto", &d, &o).ok()) << c.text;
    const Status s = ValidateRanges(d, o);
    ASSERT_FALSE(s.ok()) << c.text;
    EXPECT_TRUE(Contains(s.message(), "r.textproto:1: ")) << s.message();
    EXPECT_TRUE(Contains(s.message(), c.message)) << s.message();
  }
}

TEST(ConfigFile, MissingFileIsNotFound) {
  proto::Deployment d;
  const Status st = LoadConfigFile("/nonexistent/atena.textproto", &d, nullptr);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_TRUE(Contains(st.message(), "/nonexistent/atena.textproto")) << st.message();
}

TEST(ConfigFile, RelativePathsAreTheFilesDirectorys) {
  testing::TempDir dir;
  dir.write("sub/c.textproto", "learner { checkpoint: \"../p.ckpt\" }\ndata { world: \"/abs/world\" }\n");
  proto::Deployment d;
  ASSERT_TRUE(LoadConfigFile(dir.file("sub/c.textproto"), &d, nullptr).ok());
  EXPECT_EQ(d.learner().checkpoint(), dir.file("p.ckpt"));
  EXPECT_EQ(d.data().world(), "/abs/world");
}

TEST(ConfigFlags, FlagsOverrideTheFile) {
  testing::TempDir dir;
  dir.write("c.textproto",
            "seed: 5\nlearner {\n  adaptation { lambda: 0.2 gamma: 0.3 }\n  sampling { delta: 0.4 }\n}\n"
            "bench { methods: [BASE, TENT] }\n");
  Cli cli(kTable);
  auto d = cli.Run({"--config", dir.file("c.textproto"), "--lambda", "0.9", "--method", "tent-al",
                    "--methods", "atena,meo-al", "--model-per-agent", "--world", "w"});
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_EQ(d->seed(), 5u);                            // file
  EXPECT_EQ(d->learner().adaptation().gamma(), 0.3);   // file
  EXPECT_EQ(d->learner().adaptation().lambda(), 0.9);  // flag over file
  EXPECT_EQ(d->learner().sampling().delta(), 0.4);     // file (δ: one place)
  EXPECT_EQ(d->learner().adaptation().method(), proto::TENT_AL);
  ASSERT_EQ(d->bench().methods_size(), 2);  // a list flag replaces the file's list
  EXPECT_EQ(d->bench().methods(0), proto::ATENA);
  EXPECT_EQ(d->bench().methods(1), proto::MEO_AL);
  EXPECT_TRUE(d->learner().model_per_agent());
  EXPECT_EQ(d->data().world(), std::filesystem::absolute("w").string());  // flags: the working directory's
  EXPECT_EQ(d->learner().adaptation().lr_human(), 5e-6);                  // default
  EXPECT_EQ(cli.flags.origins().at("learner.adaptation.lambda"), "--lambda");
}

// --episodes: any split file by name (a user's own split, not only a world's R2R_<split>.json),
// with a world or with real-data paths.
TEST(ConfigFlags, EpisodeFilesByNameAreSplits) {
  testing::TempDir dir;
  const std::string w = dir.file("world");
  ASSERT_TRUE(testing::WriteGeneratedWorld(w).ok());
  std::filesystem::create_directories(dir.file("mine"));
  std::filesystem::copy_file(w + "/R2R_val_unseen.json", dir.file("mine/my_split.json"));
  const size_t unseen = testing::WorldSize{}.r2r_unseen_episodes();
  {  // With the world: a user's own split is streamed by its name; a labelled one sits beside it.
    Cli cli(kTable);
    auto d = cli.Run({"--world", w, "--episodes", dir.file("mine/my_split.json"), "--episodes",
                      "extra=" + w + "/R2R_val_seen.json", "--split", "my_split"});
    ASSERT_TRUE(d.ok()) << d.message();
    ASSERT_EQ(d->data().episodes_size(), 2);
    auto ds = LoadData(d->data());
    ASSERT_TRUE(ds.ok()) << ds.message();
    ASSERT_NE(ds->split("my_split"), nullptr);
    EXPECT_EQ(ds->split("my_split")->episodes.size(), unseen);
    EXPECT_NE(ds->split("extra"), nullptr);
    EXPECT_EQ(ds->split("val_unseen"), nullptr);  // only what was named, and the streamed split
  }
  {  // Real-data paths: R2R_val_unseen.json is split val_unseen, the default streamed split.
    Cli cli(kTable);
    auto d = cli.Run({"--connectivity", w + "/connectivity", "--episodes", w + "/R2R_val_unseen.json"});
    ASSERT_TRUE(d.ok()) << d.message();
    auto ds = LoadData(d->data());
    ASSERT_TRUE(ds.ok()) << ds.message();
    EXPECT_EQ(ds->split("val_unseen")->episodes.size(), unseen);
  }
  // Comma-separated like every list flag, and relative paths are the working directory's.
  {
    Cli cli(kTable);
    auto d = cli.Run({"--connectivity", "c", "--episodes", "a/R2R_x.json,y=b/z.json"});
    ASSERT_TRUE(d.ok()) << d.message();
    ASSERT_EQ(d->data().episodes_size(), 2);
    EXPECT_EQ(d->data().episodes(0), std::filesystem::absolute("a/R2R_x.json").lexically_normal().string());
    EXPECT_EQ(d->data().episodes(1),
              "y=" + std::filesystem::absolute("b/z.json").lexically_normal().string());
  }
  // In a file, relative to the file's directory, label kept.
  dir.write("c.textproto",
            "data { connectivity: \"world/connectivity\" episodes: \"u=mine/my_split.json\" }\n");
  proto::Deployment fromfile;
  ASSERT_TRUE(LoadConfigFile(dir.file("c.textproto"), &fromfile, nullptr).ok());
  EXPECT_EQ(fromfile.data().episodes(0), "u=" + dir.file("mine/my_split.json"));
  // Errors name what is wrong.
  struct Bad {
    std::vector<std::string> args;
    std::string want;
  };
  for (const Bad& b : std::vector<Bad>{
           {{"--connectivity", w + "/connectivity", "--episodes", w + "/R2R_val_unseen.json", "--episodes",
             dir.file("mine/val_unseen.json")},
            "split 'val_unseen' is already given (" + w +
                "/R2R_val_unseen.json); name one of them SPLIT=FILE"},
           {{"--connectivity", w + "/connectivity", "--episodes", dir.file("mine/my_split.json"), "--split",
             "nope"},
            "no split 'nope' in the dataset (it has my_split); choose one with --split"},
           {{"--connectivity", w + "/connectivity", "--episodes", "s=" + dir.file("mine/absent.json")},
            dir.file("mine/absent.json")},
           {{"--connectivity", w + "/connectivity", "--episodes", "s="}, "episodes 's=': no file named"},
           {{"--connectivity", w + "/connectivity", "--train", dir.file("mine/my_split.json"), "--episodes",
             "train=" + w + "/R2R_train.json"},
            "split 'train' is already given"},
       }) {
    Cli cli(kTable);
    auto d = cli.Run(b.args);
    ASSERT_TRUE(d.ok()) << d.message();
    auto ds = LoadData(d->data());
    ASSERT_FALSE(ds.ok()) << b.want;
    EXPECT_TRUE(Contains(ds.message(), b.want)) << ds.message();
  }
}

TEST(ConfigFlags, ThePresetSeesOnlyWhatAFileOrFlagSet) {
  // Resolve() fills every default; atena+'s recipe must still tell "unset" from "set to default".
  testing::TempDir dir;
  dir.write("c.textproto", "learner {\n  adaptation { anchor: 0 }\n  sampling { delta: 0.4 }\n}\n");
  Cli cli(kTable);
  auto d = cli.Run({"--config", dir.file("c.textproto"), "--method", "atena+", "--self-margin", "0.1"});
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_TRUE(d->learner().adaptation().has_failure_lr_scale());  // filled with its default
  proto::Learner given = d->learner();
  KeepGiven(&given, "learner.", cli.flags.origins());
  EXPECT_FALSE(given.adaptation().has_failure_lr_scale());
  EXPECT_FALSE(given.sampling().has_kind());
  EXPECT_TRUE(given.adaptation().has_anchor());  // the file's, though equal to the default
  adapt::AdaptConfig a = ToAdaptConfig(d->learner().adaptation());
  adapt::SamplingConfig s = ToSamplingConfig(d->learner().sampling(), 1);
  ApplyRecipe(given, &a, &s);
  const adapt::Recipe r = adapt::AtenaPlusRecipe();
  EXPECT_EQ(a.anchor, 0.0);       // file
  EXPECT_EQ(a.self_margin, 0.1);  // flag
  EXPECT_EQ(a.failure_lr_scale, r.failure_lr_scale);
  EXPECT_EQ(s.kind, adapt::Sampling::kBudget);
  EXPECT_EQ(s.delta, 0.4);
}

TEST(ConfigFlags, BadFlagValuesNameTheFlag) {
  struct Case {
    std::vector<std::string> args;
    const char* message;
  } cases[] = {
      {{"--lambda", "abc"}, "--lambda: 'abc' is not a number"},
      {{"--lambda", "1.5"}, "--lambda: learner.adaptation.lambda: value 1.5 must be <= 1"},
      {{"--method", "smart"}, "--method: 'smart' is not one of base | tent | fstta | tent-al"},
      {{"--seed", "-1"}, "--seed: '-1' is not a whole number >= 0"},
      {{"--sweep-lambda", "0.5,x"}, "--sweep-lambda: 'x' is not a number"},
      {{"--holdout-scans", "5000"}, "--holdout-scans: data.holdout_scans: value 5000 must be <= 1000"},
  };
  for (const auto& c : cases) {
    Cli cli(kTable);
    auto d = cli.Run(c.args);
    ASSERT_FALSE(d.ok()) << c.args[0];
    EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument);
    EXPECT_TRUE(Contains(d.message(), c.message)) << d.message();
  }
}

TEST(ConfigFlags, HelpShowsTheSchemaDefault) {
  Cli cli(kTable);
  const std::string help = cli.app.help();
  EXPECT_TRUE(Contains(help, "MEO mixture weight λ (default: 0.5)")) << help;
  EXPECT_TRUE(Contains(help, "AdamW lr, human-labeled episodes (default: 5e-06)")) << help;
  EXPECT_TRUE(
      Contains(help, "base | tent | fstta | tent-al | fstta-al | meo-al | atena | atena+; default atena"))
      << help;
  EXPECT_TRUE(Contains(help, "--print-config")) << help;
}

TEST(ConfigFlags, ATableRowThatNamesNoFieldIsRefused) {
  CLI::App app;
  ConfigFlags flags;
  const Status st = flags.Register(app, {{"--lamda", "learner.adaptation.lamda", "typo"}});
  ASSERT_FALSE(st.ok());
  EXPECT_TRUE(Contains(st.message(), "learner.adaptation.lamda"));
  ConfigFlags twice;
  CLI::App app2;
  EXPECT_FALSE(twice.Register(app2, {{"--a", "seed", ""}, {"--b", "seed", ""}}).ok());
}

TEST(ConfigFlags, PrintedConfigurationReadsBackTheSame) {
  testing::TempDir dir;
  dir.write("c.textproto",
            "seed: 9\nlearner { adaptation { method: FSTTA fstta_ema: 0.5 } checkpoint: \"p.ckpt\" }\n");
  Cli cli(kTable);
  auto d = cli.Run({"--config", dir.file("c.textproto"), "--lambda", "0.3", "--sweep-lambda", "0.1,0.25",
                    "--world", "rel/world"});
  ASSERT_TRUE(d.ok()) << d.message();
  const std::string text = ConfigText(*d);
  dir.write("printed.textproto", text);

  Cli again(kTable);
  auto back = again.Run({"--config", dir.file("printed.textproto")});
  ASSERT_TRUE(back.ok()) << back.message();
  std::string diff;
  MessageDifferencer differ;
  differ.ReportDifferencesToString(&diff);
  EXPECT_TRUE(differ.Compare(*d, *back)) << diff << "\n" << text;
  // Every field is explicit: a printed file does not depend on the schema's defaults.
  EXPECT_TRUE(Contains(text, "label_timeout_s: 300")) << text;
  EXPECT_TRUE(Contains(text, "checkpoint: \"" + dir.file("p.ckpt") + "\"")) << text;
}

TEST(ConfigDefaults, SchemaDefaultsEqualTheOptionStructs) {
  proto::Deployment d;
  FillDefaults(&d);
  ASSERT_TRUE(ValidateRanges(d, {}).ok());

  const adapt::AdaptConfig a = ToAdaptConfig(d.learner().adaptation()), ea;
  EXPECT_EQ(a.method, ea.method);
  EXPECT_EQ(a.lambda, ea.lambda);
  EXPECT_EQ(a.gamma, ea.gamma);
  EXPECT_EQ(a.lr_human, ea.lr_human);
  EXPECT_EQ(a.lr_self, ea.lr_self);
  EXPECT_EQ(a.weight_decay, ea.weight_decay);
  EXPECT_EQ(a.persistent_optimizer, ea.persistent_optimizer);
  EXPECT_EQ(a.group, ea.group);
  EXPECT_EQ(a.detach_state, ea.detach_state);
  EXPECT_EQ(a.head_seed, ea.head_seed);
  EXPECT_EQ(a.tent_lr, ea.tent_lr);
  EXPECT_EQ(a.fstta_fast_steps, ea.fstta_fast_steps);
  EXPECT_EQ(a.fstta_slow_episodes, ea.fstta_slow_episodes);
  EXPECT_EQ(a.fstta_slow_lr, ea.fstta_slow_lr);
  EXPECT_EQ(a.fstta_ema, ea.fstta_ema);
  EXPECT_EQ(a.fstta_lr_clamp_lo, ea.fstta_lr_clamp_lo);
  EXPECT_EQ(a.fstta_lr_clamp_hi, ea.fstta_lr_clamp_hi);
  EXPECT_EQ(a.self_margin, ea.self_margin);
  EXPECT_EQ(a.anchor, ea.anchor);
  EXPECT_EQ(a.failure_lr_scale, ea.failure_lr_scale);
  EXPECT_EQ(a.guard_window, ea.guard_window);
  EXPECT_EQ(a.guard_z, ea.guard_z);
  EXPECT_EQ(a.use_pretrained_head, ea.use_pretrained_head);
  EXPECT_TRUE(adapt::ValidateAdaptConfig(a).ok());

  // The seeds are derived: the default deployment seed 1 gives the structs' default seeds' rule.
  const adapt::SamplingConfig s = ToSamplingConfig(d.learner().sampling(), d.seed()), es;
  EXPECT_EQ(s.kind, es.kind);
  EXPECT_EQ(s.delta, es.delta);
  EXPECT_EQ(s.fraction, es.fraction);
  EXPECT_EQ(s.total_episodes, es.total_episodes);
  EXPECT_EQ(s.human_budget, es.human_budget);
  EXPECT_EQ(s.budget_window, es.budget_window);
  EXPECT_EQ(s.seed, SeedsFor(1).sampling);

  const OracleConfig o = ToOracleConfig(d.oracle(), d.seed()), eo;
  EXPECT_EQ(o.flip_rate, eo.flip_rate);
  EXPECT_EQ(o.latency_mean_s, eo.latency_mean_s);
  EXPECT_EQ(o.latency_max_s, eo.latency_max_s);
  EXPECT_EQ(o.seed, SeedsFor(1).oracle);

  const ExperimentConfig ex;
  EXPECT_EQ(d.agent().max_steps(), ex.max_steps);
  EXPECT_EQ(d.agent().max_steps(), kMaxEpisodeSteps);
  EXPECT_EQ(d.bench().max_episodes(), ex.max_episodes);
  EXPECT_EQ(d.bench().memory_agents(), ex.memory_agents);
  EXPECT_EQ(ToExperimentMemory(d.bench().memory()), ex.memory);

  const memory::MemoryBounds mb = ToMemoryBounds(d.agent().memory_bounds()), emb;
  EXPECT_EQ(mb.max_viewpoints, emb.max_viewpoints);
  EXPECT_EQ(mb.max_buildings, emb.max_buildings);
  EXPECT_EQ(mb.max_visit_ids, emb.max_visit_ids);
  EXPECT_EQ(mb.max_objects, emb.max_objects);
  EXPECT_EQ(mb.max_neighbours, emb.max_neighbours);
  EXPECT_EQ(mb.max_image_dim, emb.max_image_dim);
  EXPECT_EQ(ToMemoryMode(d.agent().memory()), memory::MemoryMode::kOff);

  d.mutable_data()->set_world("/w");
  auto spec = ToDatasetSpec(d.data());
  ASSERT_TRUE(spec.ok());
  const DatasetSpec es_spec;
  EXPECT_EQ(spec->task, es_spec.task);
  EXPECT_EQ(spec->holdout_scans, es_spec.holdout_scans);
}

TEST(ConfigDefaults, EveryEnumValueConverts) {
  // Flag names of methods are the adapter's own names, so ParseMethod and the schema agree.
  const auto* methods = proto::Method_descriptor();
  for (int i = 0; i < methods->value_count(); ++i) {
    const auto m = ToMethod(static_cast<proto::Method>(methods->value(i)->number()));
    EXPECT_EQ(adapt::MethodName(m), FlagName(methods->value(i)));
  }
  const auto* kinds = proto::Sampling::Kind_descriptor();
  for (int i = 0; i < kinds->value_count(); ++i) {
    proto::Sampling s;
    s.set_kind(static_cast<proto::Sampling::Kind>(kinds->value(i)->number()));
    EXPECT_EQ(adapt::SamplingName(ToSamplingConfig(s, 1).kind), FlagName(kinds->value(i)));
  }
  const auto* groups = proto::Adaptation::Group_descriptor();
  for (int i = 0; i < groups->value_count(); ++i) {
    proto::Adaptation a;
    a.set_group(static_cast<proto::Adaptation::Group>(groups->value(i)->number()));
    EXPECT_TRUE(adapt::ValidateAdaptConfig(ToAdaptConfig(a)).ok()) << ToAdaptConfig(a).group;
  }
  const auto* bench_memory = proto::Bench::Memory_descriptor();
  for (int i = 0; i < bench_memory->value_count(); ++i)
    EXPECT_STREQ(ExperimentMemoryName(
                     ToExperimentMemory(static_cast<proto::Bench::Memory>(bench_memory->value(i)->number()))),
                 FlagName(bench_memory->value(i)).c_str());
  const auto* agent_memory = proto::Agent::Memory_descriptor();
  for (int i = 0; i < agent_memory->value_count(); ++i)
    EXPECT_STREQ(memory::MemoryModeName(
                     ToMemoryMode(static_cast<proto::Agent::Memory>(agent_memory->value(i)->number()))),
                 FlagName(agent_memory->value(i)).c_str());
  EXPECT_STREQ(TaskName(ToTask(proto::Data::REVERIE)), "reverie");
  EXPECT_STREQ(TaskName(ToTask(proto::Data::R2R)), "r2r");
}

TEST(ConfigData, WorldOrConnectivityNotBothNorNeither) {
  proto::Data d;
  EXPECT_EQ(ToDatasetSpec(d).status().code(), StatusCode::kInvalidArgument);
  d.set_world("/w");
  d.set_connectivity("/c");
  EXPECT_EQ(ToDatasetSpec(d).status().code(), StatusCode::kInvalidArgument);
}

TEST(StateDir, FlagThenEnvironmentThenSourceTree) {
  const char* old = std::getenv("ATENA_STATE_DIR");
  const std::string saved = old ? old : "";
  ::setenv("ATENA_STATE_DIR", "/tmp/atena-env-state", 1);
  EXPECT_EQ(ResolveStateDir("/given/"), "/given");
  EXPECT_EQ(ResolveStateDir(""), "/tmp/atena-env-state");
  ::unsetenv("ATENA_STATE_DIR");
  EXPECT_EQ(ResolveStateDir(""), std::string(ATENA_SOURCE_DIR) + "/data/state");
  if (old) ::setenv("ATENA_STATE_DIR", saved.c_str(), 1);
  EXPECT_EQ(PathOrDefault("", "/s", "x.json"), "/s/x.json");
  EXPECT_EQ(PathOrDefault("/y.json", "/s", "x.json"), "/y.json");
}

}  // namespace
}  // namespace atena::config
