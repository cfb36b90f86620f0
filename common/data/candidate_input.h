// What a policy's candidate features are made of, recorded in its checkpoint so that a policy is
// never fed features of another kind: object bags from the BBox files (the default, and what every
// checkpoint written before image features existed holds), per-view image features from a feature
// file, or both side by side.
#pragma once

#include <optional>
#include <string>

namespace atena {

enum class CandidateInput { kObjects, kImage, kImageAndObjects };

inline bool UsesObjects(CandidateInput c) { return c != CandidateInput::kImage; }
inline bool UsesImage(CandidateInput c) { return c != CandidateInput::kObjects; }

// "objects", "image", "image+objects": the flag's and the checkpoint's spelling.
inline const char* CandidateInputName(CandidateInput c) {
  switch (c) {
    case CandidateInput::kObjects:
      return "objects";
    case CandidateInput::kImage:
      return "image";
    case CandidateInput::kImageAndObjects:
      return "image+objects";
  }
  return "objects";
}
inline std::optional<CandidateInput> ParseCandidateInput(const std::string& s) {
  for (CandidateInput c :
       {CandidateInput::kObjects, CandidateInput::kImage, CandidateInput::kImageAndObjects})
    if (s == CandidateInputName(c)) return c;
  return std::nullopt;
}

}  // namespace atena
