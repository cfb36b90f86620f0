#include "common/nav/observation.h"

#include <cmath>

#include "common/core/check.h"
#include "common/core/hash.h"
#include "common/graph/geometry.h"

namespace atena {

ObservationEncoder::ObservationEncoder(const ObjectIndex* objects, int visual_dim, CandidateInput input,
                                       const ViewFeatureCache* images)
    : objects_(objects),
      visual_dim_(visual_dim),
      input_(input),
      images_(UsesImage(input) ? images : nullptr),
      image_dim_(images_ != nullptr ? images_->dim() : 0) {
  ATENA_CHECK(!UsesImage(input) || images != nullptr);
  if (objects_ != nullptr)
    for (const auto& n : objects_->names()) table_.emplace(n, CategoryEmbedding(n));
  embedder_ = [this](const std::string& name) -> Eigen::VectorXf { return Embed(name); };
}

void ObservationEncoder::set_memory_version(uint32_t version) {
  memory_ = memory::MemoryLayout{};
  if (version == 0) return;
  memory_.version = version;
  memory_.object_cols = object_cols();
  memory_.image_cols = image_dim_;
}

const Eigen::VectorXf& ObservationEncoder::Embed(const std::string& name) const {
  auto it = table_.find(name);
  if (it != table_.end()) return it->second;
  thread_local Eigen::VectorXf miss;  // names outside the index: rare, so no shared cache
  miss = CategoryEmbedding(name);
  return miss;
}

Eigen::VectorXf ObservationEncoder::CategoryEmbedding(const std::string& name) const {
  uint64_t h = Fnv1a64(name);
  Eigen::VectorXf v(visual_dim_);
  for (int i = 0; i < visual_dim_; i += 2) {
    // Box–Muller on two uniforms from the name's hash stream.
    h = SplitMix64(h);
    const double u1 = ((h >> 11) + 1.0) / 9007199254740993.0;  // (0, 1]: the log stays finite
    h = SplitMix64(h);
    const double u2 = UnitFromBits(h);
    const double r = std::sqrt(-2.0 * std::log(u1));
    v[i] = static_cast<float>(r * std::cos(2 * kPi * u2));
    if (i + 1 < visual_dim_) v[i + 1] = static_cast<float>(r * std::sin(2 * kPi * u2));
  }
  return v.normalized();
}

Result<Observation> ObservationEncoder::Encode(const NavGraph& g, int vp, double heading) const {
  const auto& nb = g.neighbors(vp);
  const int k = static_cast<int>(nb.size()) + 1;
  std::shared_ptr<const ViewFeatureCache::Entry> image;
  if (images_ != nullptr) {
    ATENA_ASSIGN_OR_RETURN(auto got, images_->Get(g.scan(), g.id(vp)));
    image = std::move(got);
  }
  Observation obs;
  obs.cand_vp.assign(nb.begin(), nb.end());
  obs.cand_vp.push_back(-1);
  obs.features.setZero(k, feature_dim());
  const std::vector<ObjectView>* objs = nullptr;
  if (objects_ != nullptr && UsesObjects(input_)) objs = &objects_->objects_at(g.scan(), g.id(vp));
  const int ow = visual_dim_;     // object columns [0, ow) when used
  const int i0 = object_cols();   // image columns [i0, i0 + image_dim_)
  const int e = i0 + image_dim_;  // geometry from here

  std::vector<int> view_of(nb.size());
  for (size_t j = 0; j < nb.size(); ++j) {
    const double hd = HeadingTo(g.position(vp), g.position(nb[j]));
    const double el = ElevationTo(g.position(vp), g.position(nb[j]));
    view_of[j] = ViewIndex(hd, el);
    if (image)
      obs.features.row(j).segment(i0, image_dim_) =
          Eigen::Map<const Eigen::RowVectorXf>(image->view(view_of[j]), image_dim_);
    const double rel = WrapAngle(hd - heading);
    auto row = obs.features.row(j);
    row[e + 1] = static_cast<float>(std::sin(rel));
    row[e + 2] = static_cast<float>(std::cos(rel));
    row[e + 3] = static_cast<float>(std::sin(el));
    row[e + 4] = static_cast<float>(std::cos(el));
    row[e + 5] = static_cast<float>(g.euclidean(vp, nb[j]) / 2.0);  // ~1 for the usual 2 m spacing
  }
  std::vector<int> counts(k, 0);
  if (objs != nullptr) {
    for (const auto& o : *objs) {
      if (o.visible_pos.empty()) continue;
      const Eigen::VectorXf& emb = Embed(o.name);
      for (size_t j = 0; j < nb.size(); ++j) {
        for (int v : o.visible_pos) {
          if (v == view_of[j]) {
            obs.features.row(j).head(ow) += emb.transpose();
            ++counts[j];
            break;
          }
        }
      }
      obs.features.row(k - 1).head(ow) += emb.transpose();
      ++counts[k - 1];
    }
  }
  for (int j = 0; j < k; ++j) {
    if (counts[j] > 0) obs.features.row(j).head(ow) /= static_cast<float>(counts[j]);
    obs.features(j, e) = static_cast<float>(std::log1p(counts[j]));
  }
  if (image)
    obs.features.row(k - 1).segment(i0, image_dim_) =
        Eigen::Map<const Eigen::RowVectorXf>(image->summary(), image_dim_);
  obs.features(k - 1, e + 6) = 1.0f;  // STOP flag
  return obs;
}

ObjectCandidates ObservationEncoder::EncodeObjects(const NavGraph& g, int vp) const {
  ObjectCandidates oc;
  if (objects_ == nullptr) return oc;
  const auto& objs = objects_->objects_at(g.scan(), g.id(vp));
  int m = 0;
  for (const auto& o : objs) m += o.visible_pos.empty() ? 0 : 1;
  oc.features.setZero(m, object_feature_dim());
  int r = 0;
  for (const auto& o : objs) {
    if (o.visible_pos.empty()) continue;
    oc.obj_ids.push_back(o.obj_id);
    oc.features.row(r).head(visual_dim_) = Embed(o.name).transpose();
    oc.features(r, visual_dim_) = static_cast<float>(o.visible_pos.size()) / kNumViews;
    ++r;
  }
  return oc;
}

}  // namespace atena
