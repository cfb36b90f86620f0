#include "common/world/world_options.h"

#include <algorithm>
#include <sstream>

namespace atena::world {

ShiftStrengths StrengthsFor(const ShiftOptions& shift, bool unseen) {
  ShiftStrengths s;
  if (!unseen) return s;
  const double k = std::clamp(shift.severity, 0, 5);
  if (shift.cooccurrence) {
    s.atypical_object_rate = 0.07 * k;
    s.atypical_target_rate = 0.12 * k;
  }
  if (shift.synonyms) s.unseen_synonym_rate = 0.15 * k;
  if (shift.layout) {
    s.extra_rooms_per_side = static_cast<int>(k) / 2;
    s.three_floor_prob = 0.2 + 0.12 * k;
    s.one_floor_prob = std::max(0.0, 0.3 - 0.06 * k);
    s.back_room_prob = 0.35 + 0.06 * k;
  }
  if (shift.detector) {
    s.miss_rate = 0.06 * k;
    s.mislabel_rate = 0.05 * k;
    s.view_drop_rate = 0.05 * k;
    s.box_jitter_px = 3.0 * k;
    s.false_positives_per_vp = 0.08 * k;
  }
  if (shift.camera) {
    s.feature_noise_sd = 0.2 + 0.15 * k;
    s.appearance_shift_sd = 0.1 * k;
  }
  return s;
}

namespace {

Status CheckRange(const char* flag, long long v, long long lo, long long hi) {
  if (v < lo || v > hi) {
    std::ostringstream m;
    m << flag << " must be in [" << lo << ", " << hi << "], got " << v;
    return Status::InvalidArgument(m.str());
  }
  return Status::Ok();
}

}  // namespace

Status Validate(const WorldOptions& o) {
  ATENA_RETURN_IF_ERROR(CheckRange("--shift-severity", o.shift.severity, 0, 5));
  ATENA_RETURN_IF_ERROR(CheckRange("--train-houses", o.train_houses, 1, 5000));
  ATENA_RETURN_IF_ERROR(CheckRange("--unseen-houses", o.unseen_houses, 1, 5000));
  ATENA_RETURN_IF_ERROR(CheckRange("--r2r-train", o.r2r.train, 1, 2000));
  ATENA_RETURN_IF_ERROR(CheckRange("--r2r-val-seen", o.r2r.val_seen, 1, 2000));
  ATENA_RETURN_IF_ERROR(CheckRange("--r2r-val-unseen", o.r2r.val_unseen, 1, 2000));
  ATENA_RETURN_IF_ERROR(CheckRange("--reverie-train", o.reverie.train, 1, 2000));
  ATENA_RETURN_IF_ERROR(CheckRange("--reverie-val-seen", o.reverie.val_seen, 1, 2000));
  ATENA_RETURN_IF_ERROR(CheckRange("--reverie-val-unseen", o.reverie.val_unseen, 1, 2000));
  ATENA_RETURN_IF_ERROR(CheckRange("--feature-dim", o.feature_dim, 0, 4096));
  return Status::Ok();
}

Status ParseShiftKnobs(const std::string& list, ShiftOptions* shift) {
  ShiftOptions s = *shift;
  s.cooccurrence = s.synonyms = s.layout = s.detector = s.camera = false;
  if (list == "all") {
    s.cooccurrence = s.synonyms = s.layout = s.detector = s.camera = true;
  } else if (list != "none") {
    std::stringstream ss(list);
    std::string item;
    while (std::getline(ss, item, ',')) {
      if (item == "cooccurrence") {
        s.cooccurrence = true;
      } else if (item == "synonyms") {
        s.synonyms = true;
      } else if (item == "layout") {
        s.layout = true;
      } else if (item == "detector") {
        s.detector = true;
      } else if (item == "camera") {
        s.camera = true;
      } else {
        return Status::InvalidArgument(
            "--shifts: unknown knob '" + item +
            "' (expected all, none or a comma list of cooccurrence,synonyms,layout,detector,camera)");
      }
    }
  }
  *shift = s;
  return Status::Ok();
}

std::string ShiftKnobNames(const ShiftOptions& s) {
  std::string out;
  auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!out.empty()) out += ",";
    out += name;
  };
  add(s.cooccurrence, "cooccurrence");
  add(s.synonyms, "synonyms");
  add(s.layout, "layout");
  add(s.detector, "detector");
  add(s.camera, "camera");
  return out.empty() ? "none" : out;
}

std::string ShiftKnobHelp() {
  return R"(Distribution shift of val_unseen houses (severity s = --shift-severity, 0..5; 0 = train distribution):
  cooccurrence  objects in atypical rooms: each object is swapped for a category that does not
                belong in its room with p = 0.07*s; REVERIE targets picked among them with p = 0.12*s
  synonyms      unseen-only phrasings for rooms, objects, verbs and actions in val_unseen
                instructions, each mention with p = 0.15*s (never used in train instructions)
  layout        larger houses: s/2 extra rooms per hallway side, 3 floors with p = 0.2 + 0.12*s,
                1 floor with p = 0.3 - 0.06*s, attached back rooms with p = 0.35 + 0.06*s
  detector      noisy BBox files: per viewpoint and object missed with p = 0.06*s, mislabelled with
                p = 0.05*s, views dropped with p = 0.05*s, box jitter sd 3*s px, 0.08*s
                hallucinated objects per viewpoint
  camera        image features (features/views.h5) of val_unseen houses: sensor noise sd
                0.2 + 0.15*s (train 0.2) and a per-house appearance offset, sd 0.1*s per dimension
)";
}

}  // namespace atena::world
