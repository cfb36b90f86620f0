#include "common/app/process_main.h"

#include "common/app/exit_codes.h"
#include "common/app/heap.h"
#include "common/app/process_flags.h"
#include "common/config/state_dir.h"

namespace atena::app {

namespace {
// Runs before the members are built: the heap bound must be set before the first large
// allocation, and before the signal thread exists.
std::string BoundHeapFirst(std::string binary) {
  BoundHeapGrowth();
  return binary;
}
}  // namespace

ProcessMain::ProcessMain(std::string binary, const std::string& description)
    : binary_(BoundHeapFirst(std::move(binary))), cli_(description) {}

std::optional<int> ProcessMain::Parse(const config::FlagTable& flags, int argc, char** argv) {
  if (Status st = flags_.Register(cli_, flags); !st.ok()) return Exit(st);
  if (auto code = ParseCommandLine(cli_, argc, argv)) return *code;
  auto cfg = flags_.Resolve();
  if (!cfg.ok()) return Exit(cfg.status());
  cfg_ = std::move(cfg).value();
  return std::nullopt;
}

int ProcessMain::PrintConfig(const std::vector<std::string>& sections) const {
  return app::PrintConfig(binary_, cfg_, sections);
}

Status ProcessMain::StartLogging(const std::string& logger, const std::string& default_file) {
  ATENA_RETURN_IF_ERROR(config::CreateStateDir(cfg_.state_dir()));
  return SetupLogging(logger, cfg_.log(), default_file);
}

Result<dds::NodeOptions> ProcessMain::NodeOptionsFor(const std::string& id) const {
  ATENA_ASSIGN_OR_RETURN(dds::NodeOptions o, ToNodeOptions(cfg_.dds(), binary_ + " " + id));
  ATENA_RETURN_IF_ERROR(dds::CheckNodeOptions(o));
  return o;
}

Result<std::unique_ptr<dds::Node>> ProcessMain::MakeNode(const std::string& id) const {
  ATENA_ASSIGN_OR_RETURN(dds::NodeOptions o, NodeOptionsFor(id));
  return dds::Node::Create(o);
}

int ProcessMain::Exit(const Status& s) const { return s.ok() ? kExitOk : Fail(binary_, s); }

}  // namespace atena::app
