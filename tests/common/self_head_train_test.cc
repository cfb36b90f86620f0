// Training the self-prediction head before deployment: the metrics against hand-computed values
// and a naive pairwise AUC, the weighted loss's gradient against finite differences, training on
// synthetic data and on rollouts of a pre-trained policy in a small generated world, and the
// rollouts' mean states against the adapter's replay.
#include "common/adapt/self_head_train.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "common/adapt/replay.h"
#include "common/checkpoint/checkpoint.h"
#include "common/core/json_file.h"
#include "common/nav/dataset.h"
#include "common/nav/oracle.h"
#include "common/nav/pretrain.h"
#include "common/nav/self_head_data.h"
#include "common/world/dataset_writer.h"
#include "common/world/world_generator.h"
#include "tests/support/process_util.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

using adapt::EvaluateHeadPredictions;
using adapt::HeadData;

TEST(HeadMetrics, MatchHandComputedValues) {
  // Ties at 0.45 (one failure, two successes); no probability sits on a margin's edge.
  const std::vector<double> p = {0.2, 0.45, 0.45, 0.45, 0.9};
  const std::vector<uint8_t> y = {0, 1, 0, 1, 1};
  auto m = EvaluateHeadPredictions(p, y, {0.0, 0.1, 0.35, 0.45});
  ASSERT_TRUE(m.ok()) << m.message();
  EXPECT_EQ(m->count, 5);
  EXPECT_EQ(m->positives, 3);
  EXPECT_DOUBLE_EQ(m->base_rate, 0.6);
  EXPECT_DOUBLE_EQ(m->predicted_positive_rate, 0.2);
  EXPECT_DOUBLE_EQ(m->accuracy, 0.6);  // only 0.9 says success: right on 0.2, 0.45(y=0), 0.9
  // Pairs (positive, negative): (.45,.2) 1 ×2, (.45,.45) ½ ×2, (.9,.2) 1, (.9,.45) 1 → 5 of 6.
  EXPECT_NEAR(m->auc, 5.0 / 6.0, 1e-12);
  EXPECT_NEAR(m->brier, (0.04 + 0.3025 + 0.2025 + 0.3025 + 0.01) / 5, 1e-12);
  EXPECT_NEAR(m->log_loss, -(std::log(0.8) + 2 * std::log(0.45) + std::log(0.55) + std::log(0.9)) / 5, 1e-12);
  // Bins 2, 4, 9: |0.2 − 0|·1 + |0.45 − 2/3|·3 + |0.9 − 1|·1, over 5.
  EXPECT_NEAR(m->ece, (0.2 + 3 * (2.0 / 3 - 0.45) + 0.1) / 5, 1e-12);
  ASSERT_EQ(m->bins.size(), 10u);
  for (int b = 0; b < 10; ++b) {
    EXPECT_DOUBLE_EQ(m->bins[b].lo, b / 10.0);
    const int want = b == 2 || b == 9 ? 1 : b == 4 ? 3 : 0;
    EXPECT_EQ(m->bins[b].count, want) << "bin " << b;
  }
  EXPECT_NEAR(m->bins[4].mean_predicted, 0.45, 1e-12);
  EXPECT_NEAR(m->bins[4].observed, 2.0 / 3, 1e-12);
  EXPECT_DOUBLE_EQ(m->bins[9].observed, 1.0);
  ASSERT_EQ(m->margins.size(), 4u);
  EXPECT_EQ(m->margins[0].kept, 5);  // margin 0 keeps everything: plain accuracy
  EXPECT_DOUBLE_EQ(m->margins[0].accuracy, 0.6);
  EXPECT_EQ(m->margins[1].kept, 2);  // 0.2 and 0.9, both right
  EXPECT_DOUBLE_EQ(m->margins[1].kept_share, 0.4);
  EXPECT_DOUBLE_EQ(m->margins[1].accuracy, 1.0);
  EXPECT_EQ(m->margins[2].kept, 1);                 // |0.2 − 0.5| = 0.3 < 0.35: only 0.9 stays
  EXPECT_TRUE(std::isnan(m->margins[3].accuracy));  // nothing that confident
  EXPECT_EQ(m->margins[3].kept, 0);
}

TEST(HeadMetrics, AucEdgesAndBinEdges) {
  EXPECT_DOUBLE_EQ(adapt::RankAuc({0.1, 0.2, 0.8, 0.9}, {0, 0, 1, 1}), 1.0);
  EXPECT_DOUBLE_EQ(adapt::RankAuc({0.1, 0.2, 0.8, 0.9}, {1, 1, 0, 0}), 0.0);
  EXPECT_DOUBLE_EQ(adapt::RankAuc({0.5, 0.5, 0.5}, {1, 0, 1}), 0.5);
  EXPECT_TRUE(std::isnan(adapt::RankAuc({0.3, 0.7}, {1, 1})));
  auto m = EvaluateHeadPredictions({0.0, 1.0, 0.5}, {0, 1, 1});
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->bins[0].count, 1);
  EXPECT_EQ(m->bins[9].count, 1);  // p = 1 belongs to the last bin
  EXPECT_EQ(m->bins[5].count, 1);
  EXPECT_DOUBLE_EQ(m->accuracy, 2.0 / 3);  // p = 0.5 is not "success", as in the adapter
  EXPECT_FALSE(EvaluateHeadPredictions({0.5}, {1, 0}).ok());
  EXPECT_FALSE(EvaluateHeadPredictions({}, {}).ok());
  EXPECT_FALSE(EvaluateHeadPredictions({1.5}, {1}).ok());
  EXPECT_FALSE(EvaluateHeadPredictions({NAN}, {1}).ok());
  EXPECT_FALSE(EvaluateHeadPredictions({0.5}, {1}, {0.6}).ok());
}

TEST(HeadMetrics, RankAucEqualsNaivePairCountWithTies) {
  model::Rng rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<double> p(60);
    std::vector<uint8_t> y(60);
    for (int i = 0; i < 60; ++i) {
      p[i] = std::round(rng.Uniform() * 8) / 8;  // few distinct values: many ties
      y[i] = rng.Uniform() < 0.3 + 0.4 * p[i];
    }
    double wins = 0, pairs = 0;
    for (int i = 0; i < 60; ++i)
      for (int j = 0; j < 60; ++j)
        if (y[i] && !y[j]) {
          pairs += 1;
          wins += p[i] > p[j] ? 1.0 : p[i] == p[j] ? 0.5 : 0.0;
        }
    ASSERT_GT(pairs, 0);
    EXPECT_NEAR(adapt::RankAuc(p, y), wins / pairs, 1e-12) << "trial " << trial;
  }
}

TEST(HeadTraining, WeightedLossGradientMatchesFiniteDifferences) {
  adapt::SelfHead<double> head(6, 2);
  model::Rng rng(8);
  model::Mat<double> x(5, 6);
  for (int i = 0; i < x.size(); ++i) x.data()[i] = rng.Normal();
  const std::vector<uint8_t> y = {1, 0, 1, 1, 0};
  const std::vector<double> w = {0.6, 2.5, 0.6, 0.6, 2.5};
  const std::vector<int> rows = {4, 0, 2, 1};  // a minibatch: a subset, in shuffled order
  head.params().ZeroGrad();
  const double loss = adapt::WeightedHeadLoss(&head, x, y, w, rows, true);
  double by_hand = 0;
  for (int i : rows) {
    adapt::SelfHead<double>::Cache c;
    double unused;
    by_hand += w[i] * model::BceWithLogits<double>(head.Forward(x.row(i), &c), y[i], &unused);
  }
  EXPECT_NEAR(loss, by_hand / rows.size(), 1e-12);
  int checked = 0;
  for (int k = 0; k < head.params().size(); ++k) {
    auto& prm = head.params().at(k);
    for (int e = 0; e < prm.value.size(); ++e) {
      const double orig = prm.value.data()[e];
      prm.value.data()[e] = orig + 1e-6;
      const double lp = adapt::WeightedHeadLoss(&head, x, y, w, rows, false);
      prm.value.data()[e] = orig - 1e-6;
      const double lm = adapt::WeightedHeadLoss(&head, x, y, w, rows, false);
      prm.value.data()[e] = orig;
      EXPECT_NEAR(prm.grad.data()[e], (lp - lm) / 2e-6, 1e-7) << prm.name << "[" << e << "]";
      ++checked;
    }
  }
  EXPECT_EQ(checked, 31);  // every scalar of a width-6 head
}

// Synthetic mean states: success is likelier along one direction, 85 % of episodes succeed.
HeadData Synthetic(int n, uint64_t seed) {
  model::Rng rng(seed);
  HeadData d;
  d.states.resize(n, 8);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < 8; ++j) d.states(i, j) = static_cast<float>(rng.Normal());
    const double score = 2.0 * d.states(i, 0) - 1.5 * d.states(i, 3) + 2.5;
    d.success.push_back(rng.Uniform() < 1.0 / (1.0 + std::exp(-score)));
  }
  return d;
}

TEST(HeadTraining, LearnsASeparableSignalDeterministicallyAndKeepsTheBestEpoch) {
  const HeadData fit = Synthetic(2000, 1), val = Synthetic(400, 2), test = Synthetic(1000, 3);
  adapt::HeadTrainOptions o;
  o.batch_size = 64;
  o.max_epochs = 30;
  o.patience = 4;
  adapt::SelfHead<float> head(8, 99);
  auto r = adapt::TrainSelfHead(fit, val, o, &head);
  ASSERT_TRUE(r.ok()) << r.message();
  auto m = EvaluateHeadPredictions(adapt::PredictSuccess(head, test.states), test.success);
  ASSERT_TRUE(m.ok());
  // The Bayes AUC of this signal is about 0.86; a fresh head is near 0.5.
  EXPECT_GT(m->auc, 0.8);
  adapt::SelfHead<float> fresh(8, 99);
  auto f = EvaluateHeadPredictions(adapt::PredictSuccess(fresh, test.states), test.success);
  EXPECT_LT(std::abs(f->auc - 0.5), 0.25);
  // Balanced classes: about half the episodes predicted successful, though 85 % are.
  EXPECT_GT(m->base_rate, 0.75);
  EXPECT_LT(m->predicted_positive_rate, m->base_rate - 0.1);
  EXPECT_NEAR(r->positive_weight * m->base_rate, 0.5, 0.05);

  // The result holds the best epoch's weights, not the last epoch's.
  ASSERT_GE(r->best_epoch, 1);
  ASSERT_LE(r->best_epoch, static_cast<int>(r->epochs.size()));
  for (const auto& e : r->epochs) EXPECT_GE(e.val_loss, r->best_val_loss);
  double vwp = val.size() / (2.0 * std::count(val.success.begin(), val.success.end(), 1));
  double vwn = val.size() / (2.0 * std::count(val.success.begin(), val.success.end(), 0));
  std::vector<double> vw;
  std::vector<int> all;
  for (int i = 0; i < val.size(); ++i) vw.push_back(val.success[i] ? vwp : vwn), all.push_back(i);
  EXPECT_NEAR(adapt::WeightedHeadLoss(&head, val.states, val.success, vw, all, false), r->best_val_loss,
              1e-9);

  // Same data and options (whatever the head's own seed): the same head, bit for bit.
  adapt::SelfHead<float> again(8, 5);
  auto r2 = adapt::TrainSelfHead(fit, val, o, &again);
  ASSERT_TRUE(r2.ok());
  EXPECT_EQ(r2->best_epoch, r->best_epoch);
  EXPECT_EQ(again.params().FlattenValues(), head.params().FlattenValues());

  // Without balancing the head echoes the training prior.
  o.balance = adapt::ClassBalance::kNone;
  adapt::SelfHead<float> plain(8, 99);
  ASSERT_TRUE(adapt::TrainSelfHead(fit, val, o, &plain).ok());
  auto mp = EvaluateHeadPredictions(adapt::PredictSuccess(plain, test.states), test.success);
  EXPECT_GT(mp->predicted_positive_rate, m->predicted_positive_rate + 0.1);
}

TEST(HeadTraining, RefusesWhatItCannotLearnFrom) {
  HeadData ok = Synthetic(50, 1);
  adapt::SelfHead<float> head(8, 1);
  HeadData all_good = ok;
  std::fill(all_good.success.begin(), all_good.success.end(), 1);
  auto r = adapt::TrainSelfHead(all_good, ok, {}, &head);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("all successes"), std::string::npos) << r.message();
  EXPECT_FALSE(adapt::TrainSelfHead(ok, all_good, {}, &head).ok());  // balanced validation needs both
  adapt::HeadTrainOptions plain;
  plain.balance = adapt::ClassBalance::kNone;
  EXPECT_TRUE(adapt::TrainSelfHead(ok, all_good, plain, &head).ok());
  adapt::SelfHead<float> wide(16, 1);
  r = adapt::TrainSelfHead(ok, ok, {}, &wide);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("8 wide, the head takes 16"), std::string::npos) << r.message();
  EXPECT_FALSE(adapt::TrainSelfHead(HeadData{}, ok, {}, &head).ok());
  adapt::HeadTrainOptions bad;
  bad.lr = 0;
  EXPECT_FALSE(adapt::TrainSelfHead(ok, ok, bad, &head).ok());
  EXPECT_EQ(adapt::ParseClassBalance("reweight").value(), adapt::ClassBalance::kReweight);
  EXPECT_FALSE(adapt::ParseClassBalance("oversample").ok());
}

TEST(HeadTraining, CarveKeepsGroupsWholeAndIsSeeded) {
  std::vector<int> groups;
  for (int g = 0; g < 200; ++g)
    for (int k = 0; k < 3; ++k) groups.push_back(g * 7);  // three instructions per path
  const auto a = adapt::CarveByGroup(groups, 0.1, 1);
  EXPECT_EQ(adapt::CarveByGroup(groups, 0.1, 1), a);
  EXPECT_NE(adapt::CarveByGroup(groups, 0.1, 2), a);
  int held = 0;
  for (size_t i = 0; i < groups.size(); i += 3) {
    EXPECT_EQ(a[i], a[i + 1]);
    EXPECT_EQ(a[i], a[i + 2]);
    held += a[i];
  }
  EXPECT_EQ(held, 20);
  HeadData d = Synthetic(6, 1), more = Synthetic(4, 2);
  const HeadData sel = adapt::SelectRows(d, {5, 0});
  EXPECT_EQ(sel.states.row(0), d.states.row(5));
  EXPECT_EQ(sel.success[1], d.success[0]);
  adapt::AppendRows(&d, more);
  ASSERT_EQ(d.size(), 10);
  EXPECT_EQ(d.states.row(7), more.states.row(1));
}

// A small generated world and a policy pre-trained on it for a few epochs: success on its
// training houses is then a property of the policy's own states the head can learn.
class HeadOnWorldTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    world::WorldOptions o;
    o.train_houses = 8;
    o.unseen_houses = 2;
    o.r2r = {40, 15, 10};
    o.reverie = {4, 2, 2};
    o.write_meta = false;
    auto w = world::GenerateWorld(o);
    ASSERT_TRUE(w.ok()) << w.message();
    ASSERT_TRUE(world::WriteWorld(*w, dir_->path(), true).ok());
    auto ds = LoadDataset(WorldSpec(dir_->path(), Task::kR2R, {"train", "val_seen"}));
    ASSERT_TRUE(ds.ok()) << ds.message();
    ds_ = new Dataset(std::move(ds).value());
    std::vector<std::string> texts;
    for (const auto& e : ds_->split("train")->episodes) texts.push_back(e.instruction);
    tok_ = new Tokenizer(Tokenizer::Build(texts, 1));
    enc_ = new ObservationEncoder(ds_->objects_or_null(), 8);  // as the tools build it
    model::PolicyConfig c;
    c.dim = 32;
    c.num_heads = 2;
    c.ffn_dim = 64;
    c.vocab_size = tok_->vocab_size();
    c.max_tokens = tok_->max_len();
    c.candidate_dim = enc_->feature_dim();
    policy_ = new model::Policy<float>(c);
    PretrainOptions po;
    po.threads = 2;
    po.batch_size = 8;
    const int epochs = 10;
    Pretrainer t(policy_, {enc_, tok_}, &ds_->graphs, ds_->split("train"), nullptr, po, epochs);
    for (int e = 0; e < epochs; ++e) ASSERT_TRUE(t.RunEpoch(e).ok());
  }
  static void TearDownTestSuite() {
    delete policy_;
    delete enc_;
    delete tok_;
    delete ds_;
    delete dir_;
  }
  static testing::TempDir* dir_;
  static Dataset* ds_;
  static Tokenizer* tok_;
  static ObservationEncoder* enc_;
  static model::Policy<float>* policy_;
};
testing::TempDir* HeadOnWorldTest::dir_ = nullptr;
Dataset* HeadOnWorldTest::ds_ = nullptr;
Tokenizer* HeadOnWorldTest::tok_ = nullptr;
ObservationEncoder* HeadOnWorldTest::enc_ = nullptr;
model::Policy<float>* HeadOnWorldTest::policy_ = nullptr;

TEST_F(HeadOnWorldTest, RolloutMeanStateIsWhatTheAdapterReplays) {
  const EpisodeSet& eps = *ds_->split("val_seen");
  for (ActionMode mode : {ActionMode::kGreedy, ActionMode::kSample}) {
    model::Rng rng(3);
    model::Policy<float>::EpisodeCache cache, replayed;
    Trajectory traj;
    RolloutOptions ro;
    ro.mode = mode;
    for (int i = 0; i < 20; ++i) {
      const Episode& ep = eps.episodes[i];
      ASSERT_TRUE(
          Rollout(*policy_, {enc_, tok_}, *ds_->graphs.find(ep.scan), ep, ro, &rng, &cache, &traj).ok());
      adapt::Replay(*policy_, traj, &replayed);
      ASSERT_EQ(replayed.num_steps, cache.num_steps);
      EXPECT_EQ(adapt::MeanState(cache), adapt::MeanState(replayed)) << ep.instr_id;  // bit for bit
    }
  }
}

TEST_F(HeadOnWorldTest, LabelsAreTheOraclesAndTheTrainedHeadBeatsChance) {
  HeadRolloutOptions ro;
  ro.threads = 2;
  auto train = CollectHeadRollouts(*policy_, {enc_, tok_}, ds_->graphs, *ds_->split("train"), nullptr, ro);
  ASSERT_TRUE(train.ok()) << train.message();
  const int n = train->data.size();
  ASSERT_EQ(n, static_cast<int>(ds_->split("train")->episodes.size()));
  const int wins = static_cast<int>(std::count(train->data.success.begin(), train->data.success.end(), 1));
  EXPECT_NEAR(100.0 * wins / n, train->eval.mean.sr, 1e-9);
  // The same labels as the oracle gives, episode by episode (a rollout of a few episodes again).
  ScriptedOracle oracle(&ds_->graphs, ds_->split("train"), nullptr, {});
  for (int i = 0; i < 10; ++i) {
    const Episode& ep = ds_->split("train")->episodes[i];
    model::Policy<float>::EpisodeCache cache;
    Trajectory traj;
    ASSERT_TRUE(
        Rollout(*policy_, {enc_, tok_}, *ds_->graphs.find(ep.scan), ep, {}, nullptr, &cache, &traj).ok());
    EXPECT_EQ(*oracle.Truth(traj), static_cast<bool>(train->data.success[i])) << ep.instr_id;
    EXPECT_EQ(adapt::MeanState(cache), train->data.states.row(i)) << ep.instr_id;
  }
  // Same rollouts with two threads or one.
  ro.threads = 1;
  auto again = CollectHeadRollouts(*policy_, {enc_, tok_}, ds_->graphs, *ds_->split("train"), nullptr, ro);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->data.states, train->data.states);
  EXPECT_EQ(again->data.success, train->data.success);

  // Fit on the training houses' paths, pick the epoch on a carved part, test on val_seen.
  const auto is_val = adapt::CarveByGroup(train->path_index, 0.15, 1);
  std::vector<int> fit_rows, val_rows;
  for (int i = 0; i < n; ++i) (is_val[i] ? val_rows : fit_rows).push_back(i);
  HeadData fit = adapt::SelectRows(train->data, fit_rows), stop = adapt::SelectRows(train->data, val_rows);
  // As atena-train-head does: sampled-action rollouts add the failures greedy ones lack.
  for (uint64_t k = 1; k <= 3; ++k) {
    HeadRolloutOptions so = ro;
    so.mode = ActionMode::kSample;
    so.seed = k;
    auto more = CollectHeadRollouts(*policy_, {enc_, tok_}, ds_->graphs, *ds_->split("train"), nullptr, so);
    ASSERT_TRUE(more.ok()) << more.message();
    adapt::AppendRows(&fit, adapt::SelectRows(more->data, fit_rows));
    adapt::AppendRows(&stop, adapt::SelectRows(more->data, val_rows));
  }
  adapt::SelfHead<float> head(policy_->config().dim, 1);
  adapt::HeadTrainOptions o;
  o.batch_size = 32;
  auto r = adapt::TrainSelfHead(fit, stop, o, &head);
  ASSERT_TRUE(r.ok()) << r.message();
  auto test = CollectHeadRollouts(*policy_, {enc_, tok_}, ds_->graphs, *ds_->split("val_seen"), nullptr, ro);
  ASSERT_TRUE(test.ok());
  auto m = EvaluateHeadPredictions(adapt::PredictSuccess(head, test->data.states), test->data.success);
  ASSERT_TRUE(m.ok());
  const adapt::SelfHead<float> fresh(policy_->config().dim, 17);
  auto f = EvaluateHeadPredictions(adapt::PredictSuccess(fresh, test->data.states), test->data.success);
  std::fprintf(stderr, "train SR %.1f, val_seen SR %.1f: trained head AUC %.3f (epoch %d), fresh head %.3f\n",
               train->eval.mean.sr, 100 * m->base_rate, m->auc, r->best_epoch, f->auc);
  // Measured: AUC 0.637 (this world and seed); 0.64–0.75 over world seeds 1–4 × head seeds 1–2.
  // The fresh head the paper starts from: 0.39 here.
  EXPECT_GT(m->auc, 0.58);
  EXPECT_GT(m->auc, f->auc + 0.15);
}

TEST_F(HeadOnWorldTest, TrainHeadToolWritesThePolicyWithItsHeadAndAReport) {
  const std::string in = dir_->file("policy.ckpt"), out = dir_->file("head.ckpt"),
                    rep = dir_->file("head.json");
  ASSERT_TRUE(SaveCheckpoint(in, *policy_, *tok_, {8, "r2r", "test policy"}).ok());
  auto run = [&](std::vector<std::string> args) {
    testing::Process p;
    EXPECT_TRUE(p.Start("atena-train-head", args, dir_->file("run.log")));
    const int code = p.Wait(120);
    return std::make_pair(code, p.Output());
  };
  auto [code, log] = run({"--checkpoint", in, "--world", dir_->path(), "--out", out, "--report", rep,
                          "--sampled-rollouts", "1", "--epochs", "5"});
  ASSERT_EQ(code, 0) << log;
  auto loaded = LoadCheckpoint(out);
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  ASSERT_NE(loaded->self_head, nullptr);
  EXPECT_NE(loaded->meta.notes.find("test policy; self head:"), std::string::npos) << loaded->meta.notes;
  for (int i = 0; i < policy_->params().size(); ++i)
    ASSERT_EQ(loaded->policy->params().at(i).value, policy_->params().at(i).value);
  auto j = ReadJsonFile(rep);
  ASSERT_TRUE(j.ok()) << j.message();
  for (const char* split : {"train_fit", "train_val", "val_seen", "val_unseen"}) {
    ASSERT_TRUE(j->at("splits").contains(split)) << split;
    const auto& s = j->at("splits").at(split);
    EXPECT_EQ(s.at("reliability").size(), 10u) << split;
    EXPECT_EQ(s.at("margins").size(), 3u) << split;
    EXPECT_TRUE(s.at("fresh_head").contains("auc")) << split;
    int binned = 0;
    for (const auto& b : s.at("reliability")) binned += b.at("count").get<int>();
    EXPECT_EQ(binned, s.at("count").get<int>()) << split;
  }
  EXPECT_LE(j->at("training").at("best_epoch").get<int>(), 5);
  // The stored head gives the val_seen accuracy the report states.
  HeadRolloutOptions ro;
  auto seen = CollectHeadRollouts(*policy_, {enc_, tok_}, ds_->graphs, *ds_->split("val_seen"),
                                  ds_->objects_or_null(), ro);
  ASSERT_TRUE(seen.ok());
  auto m = EvaluateHeadPredictions(adapt::PredictSuccess(*loaded->self_head, seen->data.states),
                                   seen->data.success);
  EXPECT_DOUBLE_EQ(m->accuracy, j->at("splits").at("val_seen").at("accuracy").get<double>());

  EXPECT_EQ(run({"--checkpoint", dir_->file("missing.ckpt"), "--world", dir_->path(), "--out", out}).first,
            1);
  auto wrong = run({"--checkpoint", in, "--world", dir_->path(), "--out", out, "--task", "reverie"});
  EXPECT_EQ(wrong.first, 2);
  EXPECT_NE(wrong.second.find("was trained for r2r, --task is reverie"), std::string::npos) << wrong.second;
  EXPECT_EQ(run({"--checkpoint", in, "--world", dir_->path(), "--out", in}).first, 2);
}

}  // namespace
}  // namespace atena
