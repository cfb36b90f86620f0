// A console's decision journal as a restarted console reads it: LabelDesk::Open replays it
// (oracle_console/label_desk.h: ScanJournal into a JournalDigest, the decisions rebuilt, a damaged
// tail cut and kept aside, the journal compacted), and ReadJournal on what that left.
//
// Input: the first byte chooses raw (even: the rest is the file) or framed (odd: each further
// part is one record's protobuf body, framed here as the journal writes it: varint length, body,
// 64-bit checksum, so the replay sees the records and not only the framing).
// Invariants checked: the compacted journal reads back whole (no damage), and a second open of it
// replays the same unfinished decisions.
#include <optional>
#include <string>
#include <vector>

#include "common/core/hash.h"
#include "oracle_console/journal.h"
#include "oracle_console/label_desk.h"
#include "tests/fuzz/fuzz_util.h"

namespace {

using atena::fuzz::Fail;
namespace console = atena::console;

std::string Framed(const std::vector<std::string>& bodies) {
  std::string out;
  for (const std::string& b : bodies) {
    uint64_t n = b.size();
    do {
      out.push_back(static_cast<char>((n & 0x7f) | (n >= 0x80 ? 0x80 : 0)));
      n >>= 7;
    } while (n != 0);
    out += b;
    const uint64_t sum = atena::Checksum64(b.data(), b.size());
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((sum >> (8 * i)) & 0xff));
  }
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
    atena::fuzz::WriteBytes(path, Framed(atena::fuzz::SplitParts(data + 1, size - 1, 4096)));
  } else {
    atena::fuzz::WriteBytes(path, std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  }
  const auto first = OpenDesk(path);
  if (!first) return 0;
  auto read = console::ReadJournal(path);
  if (!read.ok()) Fail("the journal a desk left cannot be read: " + read.message());
  if (!read->damage.empty()) Fail("the journal a desk left is damaged: " + read->damage);
  const auto second = OpenDesk(path);
  if (!second) Fail("the journal a desk left is refused by the next desk");
  if (second->pending != first->pending || second->unconfirmed != first->unconfirmed)
    Fail("a second replay changed the unfinished decisions");
  return 0;
}
