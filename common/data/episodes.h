// R2R and REVERIE episode files (GUIDE §4). One Episode per instruction: R2R instr_id is
// "<path_id>_<j>"; REVERIE instr_id is "<id>_<j>" with id = "<path_id>_<objId>".
#pragma once

#include <map>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace atena {

enum class Task { kR2R, kReverie };
const char* TaskName(Task t);
Result<Task> ParseTask(const std::string& s);

// Moves an agent may make in one episode, both tasks (the authors' protocol): the default of
// every rollout, experiment and process.
inline constexpr int kMaxEpisodeSteps = 15;

// One path entry of the file (shared by its instructions).
struct PathEntry {
  std::string scan;
  int path_id = 0;
  std::vector<std::string> path;  // reference viewpoints, start first
  double heading = 0.0;           // initial heading (radians)
  double distance = 0.0;          // R2R: length of `path` (metres); REVERIE files may omit it
  std::vector<std::string> instructions;
  // REVERIE only.
  int obj_id = -1;
  std::string id;  // "<path_id>_<objId>"
};

struct Episode {
  std::string instr_id;
  std::string scan;
  std::vector<std::string> path;
  double heading = 0.0;
  std::string instruction;
  int obj_id = -1;     // REVERIE target object; -1 for R2R
  int path_index = 0;  // index of its PathEntry in the file
};

struct EpisodeSet {
  Task task = Task::kR2R;
  std::vector<PathEntry> paths;
  std::vector<Episode> episodes;  // one per instruction, file order
  std::map<std::string, int> by_instr_id;
  const Episode* find(const std::string& instr_id) const;
};

// The first instruction of every path (file order): R2R has 3 instructions per path and REVERIE
// several entries (target objects) and instructions per path; on a stream with a house memory the
// later ones would find their own path remembered. Paths are told apart by (scan, path_id).
EpisodeSet FirstInstructionPerPath(const EpisodeSet& set);

// Reads an R2R_<split>.json or REVERIE_<split>.json file. Errors name the file, the entry index
// and the field.
Result<EpisodeSet> LoadEpisodes(const std::string& path, Task task);
Result<EpisodeSet> ParseEpisodes(const nlohmann::json& j, Task task, const std::string& source);
// Writes the file format back (round-trips what LoadEpisodes reads).
nlohmann::json EpisodesToJson(const std::vector<PathEntry>& paths, Task task);

}  // namespace atena
