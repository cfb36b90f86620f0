// Errors carry a code as well as a message, and the codes survive context; checks that guard
// memory safety stay in Release builds (they abort with the file, line and condition).
#include "common/core/status.h"

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "common/core/check.h"
#include "common/core/json_file.h"
#include "common/model/layers/linear.h"
#include "tests/support/test_util.h"

namespace atena {
namespace {

TEST(Status, CodesSurviveContextAndNameThemselves) {
  Status s = Status::NotFound("x.json: cannot open").WithContext("while loading the world");
  EXPECT_EQ(s.code(), StatusCode::kNotFound);
  EXPECT_EQ(s.message(), "while loading the world: x.json: cannot open");
  EXPECT_EQ(s.ToString(), "not found: while loading the world: x.json: cannot open");
  EXPECT_TRUE(Status::Ok().WithContext("ignored").ok());
  EXPECT_EQ(Status::Error("legacy").code(), StatusCode::kUnknown);
  Result<int> r = Status::Corruption("bad");
  EXPECT_EQ(r.code(), StatusCode::kCorruption);
  EXPECT_EQ(Result<int>(3).code(), StatusCode::kOk);
  // An OK status is no value: the Result is an error, in Release too.
  Result<int> broken = Status::Ok();
  EXPECT_FALSE(broken.ok());
  EXPECT_EQ(broken.code(), StatusCode::kInternal);
}

Result<std::unique_ptr<int>> MaybeBox(int v) {
  if (v < 0) return Status::InvalidArgument("negative: " + std::to_string(v));
  return std::make_unique<int>(v);
}
Result<int> Unbox(int v, int* steps) {
  ATENA_ASSIGN_OR_RETURN(auto box, MaybeBox(v));  // a move-only value is moved out
  ++*steps;
  return *box + 1;
}
Status UnboxWithContext(int v, int* out) {
  ATENA_ASSIGN_OR_RETURN_WITH(*out, Unbox(v, out), "unboxing");  // assigns to an existing lvalue
  return Status::Ok();
}

TEST(Status, AssignOrReturnGivesTheValueOrReturnsTheErrorWithItsCode) {
  int steps = 0;
  Result<int> r = Unbox(4, &steps);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, 5);
  EXPECT_EQ(steps, 1);
  Result<int> e = Unbox(-2, &steps);
  EXPECT_EQ(e.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(e.message(), "negative: -2");
  EXPECT_EQ(steps, 1);  // returned before the rest of the function ran
  int out = 0;
  EXPECT_TRUE(UnboxWithContext(6, &out).ok());
  EXPECT_EQ(out, 7);
  Status s = UnboxWithContext(-1, &out);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "unboxing: negative: -1");
}

TEST(Status, FileErrorsSayWhatKindOfFailure) {
  testing::TempDir dir;
  EXPECT_EQ(ReadJsonFile(dir.file("missing.json")).code(), StatusCode::kNotFound);
  dir.write("bad.json", "[1, 2");
  auto bad = ReadJsonFile(dir.file("bad.json"));
  EXPECT_EQ(bad.code(), StatusCode::kCorruption);
  EXPECT_NE(bad.message().find("bad.json"), std::string::npos) << bad.message();
  // A number no double holds is damage too, reported rather than thrown (tests/fuzz/crashes/json_loaders/).
  dir.write("huge.json", "[1, 1e400]");
  Result<nlohmann::json> huge = Status::Internal("not read");
  EXPECT_NO_THROW(huge = ReadJsonFile(dir.file("huge.json")));
  EXPECT_EQ(huge.code(), StatusCode::kCorruption);
  EXPECT_NE(huge.message().find("huge.json"), std::string::npos) << huge.message();
  EXPECT_EQ(WriteFileAtomically(dir.file("no/such/dir/f"), "x").code(), StatusCode::kNotFound);
  ASSERT_TRUE(WriteFileAtomically(dir.file("f"), "bytes").ok());
  EXPECT_EQ(*ReadTextFile(dir.file("f")), "bytes");
}

TEST(CheckDeathTest, FailsLoudlyInEveryBuildType) {
  EXPECT_DEATH(ATENA_CHECK(1 + 1 == 3), "check failed: 1 \\+ 1 == 3");
  // A layer fed the wrong width aborts instead of reading out of bounds (assert() would have
  // vanished in this Release build).
  model::ParamSet<float> params(1);
  model::Linear<float> lin(&params, "lin", 4, 2);
  model::Mat<float> x = model::Mat<float>::Zero(1, 3);
  model::Linear<float>::Cache cache;
  EXPECT_DEATH(lin.Forward(x, &cache), "check failed: x.cols\\(\\) == in_dim\\(\\)");
}

}  // namespace
}  // namespace atena
