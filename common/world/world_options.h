// Options of the synthetic world generator and its distribution-shift knobs.
//
// Splits: `train` and `val_seen` share the train houses (disjoint start/goal pairs); `val_unseen`
// uses new houses drawn with the shift knobs below. Severity 0 draws unseen houses from exactly the
// train distribution; every knob's strength grows linearly with severity s (0..5):
//
//  (a) cooccurrence — objects in atypical rooms. Each placed object is, with probability 0.07·s,
//      replaced by a category that does not belong in its room (only movable categories), and a
//      REVERIE target in an unseen house is, with probability 0.12·s, chosen among such objects.
//  (b) synonyms — words never seen in train instructions. Each room, object, verb and action
//      mention in val_unseen instructions uses an unseen-only phrasing with probability 0.15·s.
//  (c) layout — larger houses. Each side of the hallway gets s/2 (integer) extra rooms, a 3-floor
//      house becomes likelier (p = 0.2 + 0.12·s, 1-floor p = 0.3 − 0.06·s) and rooms get an
//      attached back room (ensuite, closet, pantry, balcony) with p = 0.35 + 0.06·s.
//  (d) detector — noisy BBox annotations as a detector in a new building produces. Per viewpoint
//      and object: missed with p = 0.06·s, mislabelled as a confusable category with p = 0.05·s,
//      each listed view dropped with p = 0.05·s (one is always kept), box corners jittered by
//      N(0, (3·s px)²); plus on average 0.08·s hallucinated objects per viewpoint.
//
//  (e) camera — per-view image features (features/views.h5) as another building's camera sees
//      it: sensor noise N(0, (0.2 + 0.15·s)²) on every value (train houses: 0.2²) and a per-house
//      appearance offset N(0, (0.1·s)²) per dimension (train houses: none).
//
// REVERIE goals are computed from the (noisy) annotations, so a goal viewpoint always lists its
// target in its BBox file.
#pragma once

#include <cstdint>
#include <string>

#include "common/core/status.h"

namespace atena::world {

struct ShiftOptions {
  int severity = 3;  // 0..5, applies to val_unseen houses only
  bool cooccurrence = true;
  bool synonyms = true;
  bool layout = true;
  bool detector = true;
  bool camera = true;
};

// The numbers each knob turns into (all zero / train values for train houses).
struct ShiftStrengths {
  double atypical_object_rate = 0.0;
  double atypical_target_rate = 0.0;
  double unseen_synonym_rate = 0.0;
  int extra_rooms_per_side = 0;
  double one_floor_prob = 0.3;
  double three_floor_prob = 0.2;
  double back_room_prob = 0.35;
  double miss_rate = 0.0;
  double mislabel_rate = 0.0;
  double view_drop_rate = 0.0;
  double box_jitter_px = 0.0;
  double false_positives_per_vp = 0.0;
  double feature_noise_sd = 0.2;     // image features: per-value sensor noise
  double appearance_shift_sd = 0.0;  // image features: per-house, per-dimension offset
};

// Train strengths when `unseen` is false; else those of `shift`.
ShiftStrengths StrengthsFor(const ShiftOptions& shift, bool unseen);

struct EpisodeCounts {
  int train = 0;       // per train house
  int val_seen = 0;    // per train house, start/goal pairs disjoint from train
  int val_unseen = 0;  // per unseen house
};

struct WorldOptions {
  uint64_t seed = 1;
  int train_houses = 60;
  int unseen_houses = 10;
  EpisodeCounts r2r{60, 6, 40};      // R2R paths (3 instructions each)
  EpisodeCounts reverie{40, 6, 30};  // REVERIE paths (3 instructions each)
  ShiftOptions shift;
  // D of the per-view image features written to features/views.h5 (0: none). 64 keeps the
  // embedded world small; real files have 512–2048.
  int feature_dim = 64;
  bool write_meta = true;  // meta/: manifest + per-house ground truth (not a real-data format)
};

// Checks ranges; the message names the option as the command line spells it.
Status Validate(const WorldOptions& o);
// Parses "all", "none" or a comma list of cooccurrence,synonyms,layout,detector,camera.
Status ParseShiftKnobs(const std::string& list, ShiftOptions* shift);
std::string ShiftKnobNames(const ShiftOptions& shift);
// The knob documentation printed by `atena-world --help`.
std::string ShiftKnobHelp();

}  // namespace atena::world
