// The deployment configuration file (common/config/config_file.h, protobuf text format) as every
// process reads it (ConfigFlags::Resolve without flags): parse, defaults, relative paths, the
// range check, and then the conversions into the option structs and their own checks.
// Invariant checked: whatever parses prints (ConfigText) as text that parses to the same message.
#include <google/protobuf/util/field_comparator.h>
#include <google/protobuf/util/message_differencer.h>

#include <string>

#include "agent/agent_config.h"
#include "common/config/config_file.h"
#include "common/config/convert.h"
#include "common/config/validate.h"
#include "learner/learner_config.h"
#include "learner/learner_service.h"
#include "oracle_console/oracle_config.h"
#include "tests/fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using atena::fuzz::Fail;
  namespace config = atena::config;
  const std::string text(reinterpret_cast<const char*>(data), size);
  atena::proto::Deployment d;
  config::Origins origins;
  atena::Status st = config::ParseConfigText(text, "fuzz.textproto", &d, &origins);
  if (!st.ok()) {
    if (st.message().empty()) Fail("a parse error without a reason");
    return 0;
  }
  atena::proto::Deployment again;
  st = config::ParseConfigText(config::ConfigText(d), "printed", &again, nullptr);
  if (!st.ok()) Fail("ConfigText prints what ParseConfigText refuses: " + st.message());
  // NaN is a value the text format prints and reads back (ValidateRanges refuses it below), and
  // is never equal to itself: compare it as equal (a 10-minute run found `gold_rate: nan`).
  google::protobuf::util::DefaultFieldComparator nan_equal;
  nan_equal.set_treat_nan_as_equal(true);
  google::protobuf::util::MessageDifferencer diff;
  diff.set_field_comparator(&nan_equal);
  if (!diff.Compare(d, again)) Fail("ConfigText does not round-trip");

  config::FillDefaults(&d);
  config::ResolveRelativePaths(&d, "/fuzz/config");
  if (!config::ValidateRanges(d, origins).ok()) return 0;
  (void)atena::adapt::ValidateAdaptConfig(config::ToAdaptConfig(d.learner().adaptation()));
  (void)atena::adapt::ValidateSamplingConfig(config::ToSamplingConfig(d.learner().sampling(), d.seed()));
  (void)config::ToOracleConfig(d.oracle(), d.seed());
  (void)config::ToDatasetSpec(d.data());
  (void)atena::ValidateLearnerOptions(atena::ToLearnerOptions(d.learner()));
  (void)atena::ToAgentOptions(d.agent(), d.data());
  (void)atena::ToOracleServiceOptions(d.oracle());
  (void)atena::console::ValidateDeskOptions(atena::ToDeskOptions(d.console()));
  return 0;
}
