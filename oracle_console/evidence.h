// What the console shows a labeler as evidence for "did the agent succeed?": only what the agent
// itself could observe — the objects annotated at the viewpoints it visited (the same BBox
// annotations its policy reads), the geometry of its path, and its own REVERIE pick — never the
// episode's goal. No curses here: the Screen draws EvidenceLines, tests read them directly.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "common/data/objects.h"
#include "common/graph/graph_set.h"
#include "common/service/messages.h"

namespace atena::console {

// Relative to the agent's heading: ahead |Δ| ≤ 45°, right 45° < Δ ≤ 135° (headings grow clockwise),
// left −135° ≤ Δ < −45°, behind otherwise.
enum class Direction { kAhead = 0, kRight = 1, kBehind = 2, kLeft = 3 };
const char* DirectionName(Direction d);
Direction DirectionOf(double heading, double agent_heading);

struct SeenObject {
  std::string name;
  int count = 0;       // annotated objects of this name in the direction
  bool named = false;  // a word of the instruction names it (highlighted in both places)
};

// One move in words: "turn left 90°, forward 2.3 m, up the stairs (+1.4 m)", with the objects in
// the view the agent moved towards (what its policy saw for the candidate it chose).
struct StepAccount {
  std::string text;
  std::vector<SeenObject> faced;
};

struct Span {
  size_t begin = 0, end = 0;  // bytes of the instruction, [begin, end)
};

struct PickedObject {
  int obj_id = -1;
  std::string name;  // "" when the final viewpoint has no annotation for it
  std::optional<Direction> direction;
};

struct Evidence {
  bool has_map = false;      // the scan's connectivity is loaded (steps and directions)
  bool has_objects = false;  // object annotations are loaded
  double final_heading = 0;  // radians: the last move's heading (the start heading when none)
  std::array<std::vector<SeenObject>, 4> final_view;  // by Direction; most numerous first
  std::vector<StepAccount> steps;
  std::vector<Span> highlights;        // sorted, disjoint
  std::optional<PickedObject> picked;  // REVERIE requests only
  std::vector<std::string> notes;      // what could not be shown, and why
};

// Instruction phrasings of object names beyond the names themselves (e.g. "greenery" for
// "plant"): the embedded world's catalog of household objects, a stand-in for the labeler's own
// vocabulary. Lower case.
const std::vector<std::string>& Synonyms(const std::string& object_name);

// `graphs` and `objects` may be null (then the evidence says what is missing). Never fails: an
// unknown scan or viewpoint becomes a note.
Evidence BuildEvidence(const LabelRequestMsg& r, const GraphSet* graphs, const ObjectIndex* objects);

// The evidence as display lines: text split into spans, `strong` ones to be highlighted. The
// final viewpoint first (one line per direction, named objects marked with '*'), then REVERIE's
// pick, then the path one step per line, then the notes. Lines longer than `width` wrap.
struct LinePart {
  std::string text;
  bool strong = false;
};
using EvidenceLine = std::vector<LinePart>;
std::vector<EvidenceLine> EvidenceLines(const Evidence& e, int width);

}  // namespace atena::console
