#include "oracle_console/evidence.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "common/graph/geometry.h"
#include "common/world/phrasings.h"

namespace atena::console {

namespace {

// Where any phrasing of `name` occurs in the instruction's words (a person knows every phrasing).
std::vector<Span> Occurrences(const std::vector<world::TextWord>& words, const std::string& name) {
  std::vector<std::string> phrasings{name};
  for (const auto& s : Synonyms(name)) phrasings.push_back(s);
  std::vector<Span> found;
  for (const auto& p : phrasings)
    for (const auto& m : world::FindPhrase(words, p))
      found.push_back({words[m.first].begin, words[m.last - 1].end});
  return found;
}

std::vector<Span> Merge(std::vector<Span> s) {
  std::sort(s.begin(), s.end(), [](const Span& a, const Span& b) { return a.begin < b.begin; });
  std::vector<Span> out;
  for (const Span& x : s) {
    if (!out.empty() && x.begin <= out.back().end)
      out.back().end = std::max(out.back().end, x.end);
    else
      out.push_back(x);
  }
  return out;
}

// The mean heading of the views an object is visible in (a wide object spans several bins).
std::optional<double> ObjectHeading(const ObjectView& o) {
  double sx = 0, sy = 0;
  std::set<int> bins;
  for (int v : o.visible_pos)
    if (v >= 0 && v < kNumViews) bins.insert(v % kNumHeadings);
  if (bins.empty()) return std::nullopt;
  for (int b : bins) {
    const double h = b * 2 * kPi / kNumHeadings;
    sx += std::sin(h);
    sy += std::cos(h);
  }
  if (std::hypot(sx, sy) < 1e-9) return 0.0;  // seen all around: call it ahead
  double h = std::atan2(sx, sy);
  return h < 0 ? h + 2 * kPi : h;
}

// Name → count, most numerous first (then by name).
std::vector<SeenObject> Tally(const std::vector<const ObjectView*>& objs,
                              const std::set<std::string>& named) {
  std::map<std::string, int> n;
  for (const ObjectView* o : objs) ++n[o->name];
  std::vector<SeenObject> out;
  for (const auto& [name, c] : n) out.push_back({name, c, named.count(name) > 0});
  std::stable_sort(out.begin(), out.end(),
                   [](const SeenObject& a, const SeenObject& b) { return a.count > b.count; });
  return out;
}

std::string Fmt(const char* f, double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string MoveText(double turn, double distance, double rise) {
  std::string t;
  const int deg = static_cast<int>(std::lround(std::abs(turn) * 180 / kPi / 15.0)) * 15;
  if (deg >= 165)
    t = "turn around, ";
  else if (deg > 0)
    t = std::string("turn ") + (turn < 0 ? "left " : "right ") + std::to_string(deg) + "°, ";
  t += "forward " + Fmt("%.1f m", distance);
  if (rise > 0.75) t += ", up the stairs (" + Fmt("%+.1f m", rise) + ")";
  if (rise < -0.75) t += ", down the stairs (" + Fmt("%+.1f m", rise) + ")";
  return t;
}

}  // namespace

const char* DirectionName(Direction d) {
  switch (d) {
    case Direction::kAhead:
      return "ahead";
    case Direction::kRight:
      return "right";
    case Direction::kBehind:
      return "behind";
    case Direction::kLeft:
      return "left";
  }
  return "?";
}

Direction DirectionOf(double heading, double agent_heading) {
  const double d = WrapAngle(heading - agent_heading) * 180 / kPi;
  if (std::abs(d) <= 45) return Direction::kAhead;
  if (d > 45 && d <= 135) return Direction::kRight;
  if (d < -45 && d >= -135) return Direction::kLeft;
  return Direction::kBehind;
}

const std::vector<std::string>& Synonyms(const std::string& object_name) {
  return world::ObjectPhrasings(object_name, /*include_unseen=*/true);
}

namespace {
// The path as viewpoint indices of `g` (empty, with a note, when a viewpoint is not in the scan).
std::vector<int> PathIndices(const LabelRequestMsg& r, const NavGraph* g, Evidence* e) {
  std::vector<int> path;
  if (g == nullptr) return path;
  for (const auto& id : r.path_ids) {
    const int v = g->index_of(id);
    if (v < 0) {
      e->notes.push_back("viewpoint " + id + " is not in scan " + r.scan + ": no steps shown");
      return {};
    }
    path.push_back(v);
  }
  return path;
}

// What is visible at the final viewpoint: the instruction's words naming it highlighted, the
// objects by direction, and (REVERIE) the object the agent picked.
void DescribeFinalView(const LabelRequestMsg& r, const std::vector<world::TextWord>& words,
                       const std::vector<ObjectView>& at_final, Evidence* e) {
  std::set<std::string> named;
  std::vector<Span> spans;
  for (const auto& o : at_final) {
    if (named.count(o.name)) continue;
    auto occ = Occurrences(words, o.name);
    if (occ.empty()) continue;
    named.insert(o.name);
    spans.insert(spans.end(), occ.begin(), occ.end());
  }
  e->highlights = Merge(std::move(spans));
  std::array<std::vector<const ObjectView*>, 4> by_dir;
  for (const auto& o : at_final)
    if (auto h = ObjectHeading(o)) by_dir[static_cast<int>(DirectionOf(*h, e->final_heading))].push_back(&o);
  for (int d = 0; d < 4; ++d) e->final_view[d] = Tally(by_dir[d], named);
  if (r.dataset != Task::kReverie) return;
  PickedObject p;
  p.obj_id = r.pred_obj_id;
  for (const auto& o : at_final)
    if (o.obj_id == r.pred_obj_id && r.pred_obj_id >= 0) {
      p.name = o.name;
      if (auto h = ObjectHeading(o)) p.direction = DirectionOf(*h, e->final_heading);
    }
  e->picked = p;
}

// One account per move: the turn, distance and climb, and what the agent faced as it moved.
void DescribeSteps(const LabelRequestMsg& r, const NavGraph* g, const ObjectIndex* objects,
                   const std::vector<int>& path, const std::vector<double>& heading,
                   const std::vector<world::TextWord>& words, Evidence* e) {
  for (size_t i = 1; i < path.size(); ++i) {
    const auto& a = g->position(path[i - 1]);
    const auto& b = g->position(path[i]);
    StepAccount s;
    s.text = MoveText(WrapAngle(heading[i] - heading[i - 1]), std::hypot(b.x() - a.x(), b.y() - a.y()),
                      b.z() - a.z());
    if (objects != nullptr) {
      const int view = ViewIndex(heading[i], ElevationTo(a, b));
      std::vector<const ObjectView*> faced;
      for (const auto& o : objects->objects_at(r.scan, r.path_ids[i - 1]))
        if (std::find(o.visible_pos.begin(), o.visible_pos.end(), view) != o.visible_pos.end())
          faced.push_back(&o);
      std::set<std::string> faced_named;
      for (const auto* o : faced)
        if (!Occurrences(words, o->name).empty()) faced_named.insert(o->name);
      s.faced = Tally(faced, faced_named);
    }
    e->steps.push_back(std::move(s));
  }
}
}  // namespace

Evidence BuildEvidence(const LabelRequestMsg& r, const GraphSet* graphs, const ObjectIndex* objects) {
  Evidence e;
  e.final_heading = r.start_heading;
  const NavGraph* g = graphs ? graphs->find(r.scan) : nullptr;
  e.has_map = g != nullptr;
  e.has_objects = objects != nullptr;
  if (graphs == nullptr)
    e.notes.push_back("no map: start the console with --world or --connectivity for steps and directions");
  else if (g == nullptr)
    e.notes.push_back("scan " + r.scan + " is not in the loaded connectivity");
  if (objects == nullptr)
    e.notes.push_back("no object annotations: start the console with --world, or --bbox for real data");

  const std::vector<int> path = PathIndices(r, g, &e);
  // Headings along the path: the agent faces the way it last moved.
  std::vector<double> heading{r.start_heading};
  for (size_t i = 1; i < path.size(); ++i)
    heading.push_back(HeadingTo(g->position(path[i - 1]), g->position(path[i])));
  e.final_heading = heading.back();

  const std::string& final_vp = r.path_ids.empty() ? std::string() : r.path_ids.back();
  const std::vector<ObjectView> no_objects;
  const auto& at_final = objects && !final_vp.empty() ? objects->objects_at(r.scan, final_vp) : no_objects;
  const std::vector<world::TextWord> words = world::SplitWords(r.instruction);
  DescribeFinalView(r, words, at_final, &e);
  DescribeSteps(r, g, objects, path, heading, words, &e);
  return e;
}

namespace {

// Appends `parts` to `lines`, wrapping at `width` columns (counted in UTF-8 code points); a
// continuation line is indented by `indent`.
void Emit(std::vector<EvidenceLine>* lines, const EvidenceLine& parts, int width, int indent) {
  auto cols = [](const std::string& s) {
    int n = 0;
    for (unsigned char c : s) n += (c & 0xC0) != 0x80;
    return n;
  };
  // Wrap between words: each part is cut after its spaces.
  EvidenceLine pieces;
  for (const auto& p : parts) {
    size_t b = 0;
    while (b < p.text.size()) {
      size_t sp = p.text.find(' ', b);
      sp = sp == std::string::npos ? p.text.size() : sp + 1;
      pieces.push_back({p.text.substr(b, sp - b), p.strong});
      b = sp;
    }
  }
  EvidenceLine line;
  int used = 0;
  for (const auto& p : pieces) {
    if (used > indent && used + cols(p.text) > width) {
      lines->push_back(std::move(line));
      line = {{std::string(indent, ' '), false}};
      used = indent;
    }
    line.push_back(p);
    used += cols(p.text);
  }
  if (!line.empty()) lines->push_back(std::move(line));
}

void AddObjects(EvidenceLine* line, const std::vector<SeenObject>& objs) {
  for (size_t i = 0; i < objs.size(); ++i) {
    std::string t = objs[i].name;
    if (objs[i].count > 1) t += " ×" + std::to_string(objs[i].count);
    if (i + 1 < objs.size()) t += ",";
    line->push_back({objs[i].named ? "*" + t : t, objs[i].named});
    if (i + 1 < objs.size()) line->push_back({" ", false});
  }
}

}  // namespace

std::vector<EvidenceLine> EvidenceLines(const Evidence& e, int width) {
  width = std::max(width, 20);
  std::vector<EvidenceLine> lines;
  if (e.has_objects) {
    Emit(&lines, {{"At the stop (facing the last move; * named in the instruction):", true}}, width, 2);
    for (Direction d : {Direction::kAhead, Direction::kLeft, Direction::kRight, Direction::kBehind}) {
      const auto& objs = e.final_view[static_cast<int>(d)];
      std::string head = std::string("  ") + DirectionName(d);
      head.resize(10, ' ');
      EvidenceLine line{{head, false}};
      if (objs.empty()) line.push_back({"(nothing annotated)", false});
      AddObjects(&line, objs);
      Emit(&lines, line, width, 10);
    }
  }
  if (e.picked) {
    const auto& p = *e.picked;
    std::string t = p.obj_id < 0     ? "none"
                    : p.name.empty() ? "object " + std::to_string(p.obj_id) + " (not annotated at the stop)"
                                     : p.name + " (object " + std::to_string(p.obj_id) + ", " +
                                           (p.direction ? DirectionName(*p.direction) : "?") + ")";
    Emit(&lines, {{"Object picked: ", true}, {t, false}}, width, 2);
  }
  if (e.has_map) {
    Emit(&lines, {{"Path (" + std::to_string(e.steps.size()) + " moves):", true}}, width, 2);
    for (size_t i = 0; i < e.steps.size(); ++i) {
      const std::string n = std::to_string(i + 1);
      EvidenceLine line{{std::string(n.size() < 2 ? 3 : 2, ' ') + n + ". ", false}, {e.steps[i].text, false}};
      if (!e.steps[i].faced.empty()) {
        line.push_back({"; facing ", false});
        AddObjects(&line, e.steps[i].faced);
      }
      Emit(&lines, line, width, 6);
    }
    Emit(&lines, {{"  stop", false}}, width, 6);
  }
  for (const auto& n : e.notes) Emit(&lines, {{"(" + n + ")", false}}, width, 2);
  return lines;
}

}  // namespace atena::console
