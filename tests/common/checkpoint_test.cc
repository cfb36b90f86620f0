#include "common/checkpoint/checkpoint.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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
