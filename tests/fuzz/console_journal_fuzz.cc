// A console's decision journal as a restarted console reads it: LabelDesk::Open replays it
// (oracle_console/label_desk.h: ScanJournal into a JournalDigest, the decisions rebuilt, a damaged
// tail cut and kept aside, the journal compacted), and ReadJournal on what that left.
//
// Input: the first byte chooses raw (even: the rest is the file) or framed (odd: each further
// part is one record's protobuf body, framed here so that the replay sees the records and not only
// the framing: with bit 1 set as the journal writes it, in the record-log format behind its
// header; with bit 1 clear in the first format, varint length, body, 64-bit checksum, which the
// readers still accept and a desk converts).
// Invariants checked: the journal a desk left is in the record-log format and reads back whole
// (no damage), and a second open of it replays the same unfinished decisions.
#include <optional>
#include <string>
#include <vector>

#include "oracle_console/journal.h"
#include "oracle_console/label_desk.h"
#include "tests/fuzz/fuzz_util.h"
#include "tests/oracle_console/journal_formats.h"

namespace {

using atena::fuzz::Fail;
namespace console = atena::console;

std::string Framed(const std::vector<std::string>& bodies, bool record_log) {
  std::string out = record_log ? atena::testing::kLogHeader : "";
  for (const std::string& b : bodies)
    out += record_log ? atena::testing::LogFrame(b) : atena::testing::LegacyFrame(b);
  return out;
}

struct Replayed {
  size_t pending = 0, unconfirmed = 0;
};

std::optional<Replayed> OpenDesk(const std::string& path) {
  console::DeskOptions o;
  o.labeler_id = "fuzz-console";
  o.grace_s = 0;
  o.journal_path = path;
  o.history = 4;
  o.max_tombstones = 16;
  auto desk = console::LabelDesk::Open(o, console::Clock::now());
  if (!desk.ok()) {
    if (desk.message().empty()) Fail("a refusal without a reason");
    return std::nullopt;
  }
  (void)(*desk)->Recent();
  (void)(*desk)->Due(console::Clock::now());
  return Replayed{(*desk)->pending(), (*desk)->unconfirmed()};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static atena::fuzz::ScratchDir scratch("console-journal");
  if (size < 1) return 0;
  const bool framed = data[0] & 1;
  const std::string path = (scratch.Fresh() / "journal.bin").string();
  if (framed) {
    atena::fuzz::WriteBytes(path,
                            Framed(atena::fuzz::SplitParts(data + 1, size - 1, 4096), (data[0] & 2) != 0));
  } else {
    atena::fuzz::WriteBytes(path, std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  }
  const auto first = OpenDesk(path);
  if (!first) return 0;
  auto read = console::ReadJournal(path);
  if (!read.ok()) Fail("the journal a desk left cannot be read: " + read.message());
  if (!read->damage.empty()) Fail("the journal a desk left is damaged: " + read->damage);
  if (read->legacy || !atena::testing::IsRecordLogFile(path))
    Fail("the journal a desk left is not in the record-log format");
  const auto second = OpenDesk(path);
  if (!second) Fail("the journal a desk left is refused by the next desk");
  if (second->pending != first->pending || second->unconfirmed != first->unconfirmed)
    Fail("a second replay changed the unfinished decisions");
  return 0;
}
