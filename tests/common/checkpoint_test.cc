#include "common/checkpoint/checkpoint.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "common/core/hash.h"
#include "proto/checkpoint.pb.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

model::PolicyConfig SmallConfig(int dim = 16, int vocab = 10) {
  model::PolicyConfig c;
  c.dim = dim;
  c.num_heads = 2;
  c.ffn_dim = 32;
  c.vocab_size = vocab;
  c.max_tokens = 12;
  c.candidate_dim = 9;
  c.object_dim = 5;
  c.seed = 3;
  return c;
}

Tokenizer SmallTokenizer(int words = 7) {
  std::vector<std::string> w = {"<pad>", "<unk>", "<cls>"};
  for (int i = 0; i < words; ++i) w.push_back("w" + std::to_string(i));
  return Tokenizer::FromWords(w, 12);
}

TEST(Checkpoint, RoundTripKeepsEveryTensorAndVocabulary) {
  testing::TempDir dir;
  model::Policy<float> p(SmallConfig());
  p.params().at(0).value(0, 0) = 0.125f;
  ASSERT_TRUE(SaveCheckpoint(dir.file("a.ckpt"), p, SmallTokenizer(), {32, "reverie", "note"}).ok());
  auto loaded = LoadCheckpoint(dir.file("a.ckpt"));
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  EXPECT_EQ(loaded->meta.task, "reverie");
  EXPECT_EQ(loaded->tokenizer.words(), SmallTokenizer().words());
  ASSERT_EQ(loaded->policy->params().size(), p.params().size());
  for (int i = 0; i < p.params().size(); ++i) {
    EXPECT_EQ(loaded->policy->params().at(i).name, p.params().at(i).name);
    EXPECT_EQ(loaded->policy->params().at(i).value, p.params().at(i).value);
  }
  model::Policy<float> other(SmallConfig());
  other.params().Initialize(99);
  ASSERT_TRUE(LoadCheckpointInto(dir.file("a.ckpt"), &other).ok());
  EXPECT_EQ(other.params().at(0).value, p.params().at(0).value);
}

TEST(Checkpoint, RefusesTruncatedCorruptedAndMismatched) {
  testing::TempDir dir;
  model::Policy<float> p(SmallConfig());
  const std::string path = dir.file("a.ckpt");
  ASSERT_TRUE(SaveCheckpoint(path, p, SmallTokenizer(), {}).ok());
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  auto write = [&](const std::string& name, const std::string& b) {
    std::ofstream(dir.file(name), std::ios::binary) << b;
    return dir.file(name);
  };
  for (size_t cut : {size_t{0}, bytes.size() / 2, bytes.size() - 3}) {
    auto r = LoadCheckpoint(write("cut.ckpt", bytes.substr(0, cut)));
    EXPECT_FALSE(r.ok()) << "accepted a file truncated to " << cut << " bytes";
  }
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x40;  // inside the tensor data
  auto r = LoadCheckpoint(write("flip.ckpt", flipped));
  ASSERT_FALSE(r.ok());
  EXPECT_FALSE(LoadCheckpoint(dir.file("missing.ckpt")).ok());

  model::Policy<float> wider(SmallConfig(32));
  auto st = LoadCheckpointInto(path, &wider);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("dim 16 vs 32"), std::string::npos) << st.message();
  model::Policy<float> more_words(SmallConfig(16, 12));
  st = LoadCheckpointInto(path, &more_words);
  EXPECT_NE(st.message().find("vocab_size"), std::string::npos) << st.message();
  EXPECT_EQ(LoadCheckpoint(dir.file("missing.ckpt")).code(), StatusCode::kNotFound);
  EXPECT_EQ(r.code(), StatusCode::kCorruption) << r.message();
  EXPECT_FALSE(SaveCheckpoint(dir.file("b.ckpt"), p, SmallTokenizer(9), {}).ok());  // vocabulary mismatch
}

// A head-less checkpoint is written byte for byte as before the self head existed (so its
// checksum, and every file already written, stay valid). The constant is the FNV-1a 64 of the
// file the format wrote before the optional self head was added.
TEST(Checkpoint, HeadlessFileIsByteIdenticalToTheFormatBeforeTheHead) {
  testing::TempDir dir;
  model::Policy<float> p(SmallConfig());
  ASSERT_TRUE(SaveCheckpoint(dir.file("a.ckpt"), p, SmallTokenizer(), {32, "r2r", "golden"}).ok());
  std::ifstream in(dir.file("a.ckpt"), std::ios::binary);
  const std::string bytes(std::istreambuf_iterator<char>(in), {});
  EXPECT_EQ(Fnv1a64(bytes), 0x89cbec638cbef1f6ULL)
      << std::hex << Fnv1a64(bytes) << std::dec << " size " << bytes.size();
}

// A head with values that differ from any fresh initialisation, so a round trip is visible.
adapt::SelfHead<float> TrainedLookingHead(int dim) {
  adapt::SelfHead<float> h(dim, 41);
  for (int i = 0; i < h.params().size(); ++i) h.params().at(i).value.array() += 0.25f * (i + 1);
  return h;
}

TEST(Checkpoint, StoresTheSelfHeadBesideThePolicy) {
  testing::TempDir dir;
  model::Policy<float> p(SmallConfig());
  const auto head = TrainedLookingHead(16);
  ASSERT_TRUE(SaveCheckpoint(dir.file("h.ckpt"), p, SmallTokenizer(), {32, "r2r", ""}, &head.params()).ok());
  auto loaded = LoadCheckpoint(dir.file("h.ckpt"));
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  ASSERT_NE(loaded->self_head, nullptr);
  ASSERT_EQ(loaded->self_head_params(), &loaded->self_head->params());
  const auto& got = loaded->self_head->params();
  ASSERT_EQ(got.size(), head.params().size());
  for (int i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got.at(i).name, head.params().at(i).name);
    EXPECT_EQ(got.at(i).value, head.params().at(i).value) << got.at(i).name;
  }
  // The same logit as the head that was saved: what the adapter will compute.
  model::Mat<float> s = model::Mat<float>::Constant(1, 16, 0.3f);
  adapt::SelfHead<float>::Cache c1, c2;
  EXPECT_EQ(loaded->self_head->Forward(s, &c1), head.Forward(s, &c2));
  for (int i = 0; i < p.params().size(); ++i)
    EXPECT_EQ(loaded->policy->params().at(i).value, p.params().at(i).value);

  // The paths that embed or reset a policy keep working on a file with a head.
  model::Policy<float> other(SmallConfig());
  other.params().Initialize(99);
  ASSERT_TRUE(LoadCheckpointInto(dir.file("h.ckpt"), &other).ok());
  EXPECT_EQ(other.params().at(0).value, p.params().at(0).value);
  auto bytes = EncodeCheckpoint(p, SmallTokenizer(), {}, &head.params());
  ASSERT_TRUE(bytes.ok());
  auto decoded = DecodeCheckpoint(*bytes, "state: policy");
  ASSERT_TRUE(decoded.ok()) << decoded.message();
  ASSERT_NE(decoded->self_head, nullptr);
  EXPECT_EQ(decoded->self_head->params().at(0).value, head.params().at(0).value);

  // Without a head: none comes back.
  ASSERT_TRUE(SaveCheckpoint(dir.file("n.ckpt"), p, SmallTokenizer(), {}).ok());
  auto plain = LoadCheckpoint(dir.file("n.ckpt"));
  ASSERT_TRUE(plain.ok());
  EXPECT_EQ(plain->self_head, nullptr);
  EXPECT_EQ(plain->self_head_params(), nullptr);
}

TEST(Checkpoint, RefusesToSaveAHeadOfAnotherWidth) {
  testing::TempDir dir;
  model::Policy<float> p(SmallConfig());
  const adapt::SelfHead<float> narrow(8, 1);
  auto st = SaveCheckpoint(dir.file("h.ckpt"), p, SmallTokenizer(), {}, &narrow.params());
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("self_head.fc1.weight has shape 4x8"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("(dim 16) needs 8x16"), std::string::npos) << st.message();
  EXPECT_FALSE(std::filesystem::exists(dir.file("h.ckpt")));
  model::ParamSet<float> stranger;
  stranger.Add("self_head.fc3.weight", 1, 8, model::Init::kZeros);
  st = SaveCheckpoint(dir.file("h.ckpt"), p, SmallTokenizer(), {}, &stranger);
  EXPECT_NE(st.message().find("self_head.fc3.weight is not a tensor of a self head"), std::string::npos)
      << st.message();
  model::ParamSet<float> empty;
  st = SaveCheckpoint(dir.file("h.ckpt"), p, SmallTokenizer(), {}, &empty);
  EXPECT_NE(st.message().find("self head has no tensor self_head.fc1.weight"), std::string::npos)
      << st.message();
}

class HeadFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model::Policy<float> p(SmallConfig());
    const auto head = TrainedLookingHead(16);
    auto b = EncodeCheckpoint(p, SmallTokenizer(), {}, &head.params());
    ASSERT_TRUE(b.ok());
    bytes_ = *b;
    ASSERT_TRUE(proto_.ParseFromString(bytes_));
    ASSERT_GT(proto_.self_head_size(), 0);
  }
  // Writes an edited file whose checksum is right again, so only the head check can refuse it.
  Result<LoadedPolicy> LoadEdited(const std::function<void(proto::Checkpoint*)>& edit) {
    proto::Checkpoint c = proto_;
    edit(&c);
    c.set_checksum(CheckpointChecksum(c));
    return LoadBytes(c.SerializeAsString());
  }
  Result<LoadedPolicy> LoadBytes(const std::string& b) {
    std::ofstream(dir_.file("e.ckpt"), std::ios::binary) << b;
    return LoadCheckpoint(dir_.file("e.ckpt"));
  }
  testing::TempDir dir_;
  std::string bytes_;
  proto::Checkpoint proto_;
};

TEST_F(HeadFileTest, TruncatedOrFlippedHeadIsRefused) {
  ASSERT_TRUE(LoadBytes(bytes_).ok());
  // The head is the file's last field; its last tensor (fc2.bias, one float) ends the file.
  const size_t head_bytes = proto_.self_head(0).ByteSizeLong();
  for (size_t cut : {size_t{1}, size_t{3}, size_t{5}, head_bytes / 2, head_bytes + 2}) {
    auto r = LoadBytes(bytes_.substr(0, bytes_.size() - cut));
    EXPECT_FALSE(r.ok()) << "accepted a file missing its last " << cut << " bytes";
  }
  std::string flipped = bytes_;
  flipped[bytes_.size() - 2] ^= 0x10;  // inside fc2.bias's value
  auto r = LoadBytes(flipped);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.code(), StatusCode::kCorruption) << r.message();
  // Dropping the whole head also breaks the checksum: a file cannot silently lose its head.
  proto::Checkpoint c = proto_;
  c.clear_self_head();
  r = LoadBytes(c.SerializeAsString());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("checksum mismatch"), std::string::npos) << r.message();
}

TEST_F(HeadFileTest, MismatchedHeadTensorsAreRefusedByName) {
  auto expect_refused = [&](const std::function<void(proto::Checkpoint*)>& edit, const std::string& what) {
    auto r = LoadEdited(edit);
    ASSERT_FALSE(r.ok()) << "accepted: " << what;
    EXPECT_EQ(r.code(), StatusCode::kCorruption) << r.message();
    EXPECT_NE(r.message().find(what), std::string::npos) << r.message();
  };
  expect_refused([](proto::Checkpoint* c) { c->mutable_self_head(0)->set_name("self_head.fcX.weight"); },
                 "self head tensor self_head.fcX.weight is not a tensor of a self head");
  expect_refused([](proto::Checkpoint* c) { c->mutable_self_head()->RemoveLast(); },
                 "self head has no tensor self_head.fc2.bias");
  expect_refused([](proto::Checkpoint* c) { *c->add_self_head() = c->self_head(0); },
                 "self head tensor self_head.fc1.weight appears twice");
  expect_refused([](proto::Checkpoint* c) { c->mutable_self_head(0)->mutable_data()->RemoveLast(); },
                 "self head tensor self_head.fc1.weight has shape 8x16 but 127 values");
  expect_refused([](proto::Checkpoint* c) { c->mutable_self_head(0)->mutable_data()->Set(5, NAN); },
                 "self head tensor self_head.fc1.weight holds a non-finite value");
  // A head for another width (dim 8) in a dim-16 policy's file.
  expect_refused(
      [](proto::Checkpoint* c) {
        const adapt::SelfHead<float> narrow(8, 1);
        c->clear_self_head();
        for (int i = 0; i < narrow.params().size(); ++i) {
          const auto& p = narrow.params().at(i);
          auto* t = c->add_self_head();
          t->set_name(p.name);
          t->set_rows(static_cast<int>(p.value.rows()));
          t->set_cols(static_cast<int>(p.value.cols()));
          t->mutable_data()->Add(p.value.data(), p.value.data() + p.value.size());
        }
      },
      "self head tensor self_head.fc1.weight has shape 4x8, a head for this policy (dim 16) needs 8x16");
  // The untouched file loads (the edits above are what is refused).
  EXPECT_TRUE(LoadEdited([](proto::Checkpoint*) {}).ok());
}

TEST(Tokenizer, SplitsLowercasesAndBuildsDeterministicVocabulary) {
  EXPECT_EQ(Tokenizer::Split("Walk past the Sofa, then STOP."),
            (std::vector<std::string>{"walk", "past", "the", "sofa", ",", "then", "stop", "."}));
  auto t = Tokenizer::Build({"go left", "go right", "go left now"}, 2);
  EXPECT_EQ(t.words(), (std::vector<std::string>{"<pad>", "<unk>", "<cls>", "go", "left"}));
  EXPECT_EQ(t.Encode("Go RIGHT left"), (std::vector<int>{Tokenizer::kCls, 3, Tokenizer::kUnk, 4}));
  auto shortt = Tokenizer::Build({"a b c d e f"}, 1, 4);
  EXPECT_EQ(shortt.Encode("a b c d e f").size(), 4u);
}

}  // namespace
}  // namespace atena
