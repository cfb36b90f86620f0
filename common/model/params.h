// Named parameter tensors of a model. Layers register their tensors here at construction and keep
// raw pointers to them, so a ParamSet must outlive the layers built on it; it is movable (pointers
// stay valid because each Param is heap-allocated once) but not copyable. Cast<U>() makes an
// independent copy in another scalar type, e.g. to check a float model's gradients in double.
//
// Groups select what test-time adaptation may update:
//   "norm"  every LayerNorm scale and shift (LayerNorm registers them there itself);
//   "head"  scoring layers, marked by the caller with SetGroup(prefix, "head");
//   "body"  everything else (the default);
//   "all"   a virtual group matching every parameter.
// Iteration, flattening and ZeroGrad of a group visit parameters in registration order.
//
// Instantiated for float and double.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/core/check.h"
#include "common/model/layers/tensor.h"

namespace atena::model {

inline constexpr std::string_view kGroupAll = "all";
inline constexpr std::string_view kGroupNorm = "norm";
inline constexpr std::string_view kGroupHead = "head";
inline constexpr std::string_view kGroupBody = "body";

// How Initialize() fills a tensor. Weights are stored out×in (PyTorch layout), so fan_in = cols
// and fan_out = rows.
enum class Init {
  kZeros,
  kOnes,
  kXavierUniform,  // U(-a, a), a = sqrt(6 / (fan_in + fan_out))
  kKaimingNormal,  // N(0, 2 / fan_in): ReLU layers
  kNormal,         // N(0, scale^2): embeddings (BERT uses scale 0.02)
  kUniform,        // U(-scale, scale)
};

template <typename T>
struct Param {
  std::string name;
  std::string group;
  Mat<T> value;
  Mat<T> grad;  // same shape as value; Backward calls add into it
  Init init = Init::kZeros;
  double init_scale = 0.0;  // kNormal: std; kUniform: bound; otherwise unused
};

template <typename T>
class ParamSet {
 public:
  // Each parameter is initialised from its own stream seeded by (seed, name), so adding or
  // reordering layers never changes another layer's initial values.
  explicit ParamSet(uint64_t seed = 0) : seed_(seed) {}
  ParamSet(ParamSet&&) noexcept = default;
  ParamSet& operator=(ParamSet&&) noexcept = default;
  ParamSet(const ParamSet&) = delete;
  ParamSet& operator=(const ParamSet&) = delete;

  // Registers and initialises a rows×cols tensor with a zero grad. A duplicate name is a
  // programming error: the tensor is still created (so the returned pointer is usable) but the set
  // records the error, which ok()/error() report.
  Param<T>* Add(std::string name, int rows, int cols, Init init, double init_scale = 0.0,
                std::string group = std::string(kGroupBody));

  // False after a registration error (duplicate name); error() names the first one.
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  // nullptr when absent.
  Param<T>* Find(std::string_view name);
  const Param<T>* Find(std::string_view name) const;

  int size() const { return static_cast<int>(params_.size()); }
  Param<T>& at(int i) { return *params_[i]; }
  const Param<T>& at(int i) const { return *params_[i]; }

  // Parameters of `group` ("all" = every parameter) in registration order.
  std::vector<Param<T>*> Group(std::string_view group);
  std::vector<const Param<T>*> Group(std::string_view group) const;
  // Moves every parameter whose name starts with `name_prefix` into `group`, except LayerNorm
  // parameters: they stay in "norm" so the norm-only adaptation regime always sees every LayerNorm.
  // Returns how many moved.
  int SetGroup(std::string_view name_prefix, std::string_view group);

  void ZeroGrad(std::string_view group = kGroupAll);
  // Re-draws every parameter's value from `seed` (see the constructor); grads are zeroed.
  void Initialize(uint64_t seed);
  uint64_t seed() const { return seed_; }

  // Total number of scalars in `group`.
  Eigen::Index NumElements(std::string_view group = kGroupAll) const;
  // Values (or grads) of `group` concatenated in registration order, each tensor row-major.
  Vec<T> FlattenValues(std::string_view group = kGroupAll) const;
  Vec<T> FlattenGrads(std::string_view group = kGroupAll) const;
  // Inverse of FlattenValues. Returns false (changing nothing) if the length does not match.
  bool UnflattenValues(std::string_view group, const VecRef<T>& flat);
  bool UnflattenGrads(std::string_view group, const VecRef<T>& flat);

  // An independent copy with values and grads converted to scalar U; names, groups and order kept.
  template <typename U>
  ParamSet<U> Cast() const;
  // Copies values from `src` by name. Every parameter here must exist in `src` with the same shape
  // (extra ones in `src` are ignored); otherwise returns false and changes nothing.
  template <typename U>
  bool CopyValuesFrom(const ParamSet<U>& src);

 private:
  static bool InGroup(const Param<T>& p, std::string_view group) {
    return group == kGroupAll || p.group == group;
  }
  void InitializeOne(Param<T>* p) const;

  uint64_t seed_;
  std::vector<std::unique_ptr<Param<T>>> params_;
  std::string error_;
};

template <typename T>
template <typename U>
ParamSet<U> ParamSet<T>::Cast() const {
  ParamSet<U> out(seed_);
  for (const auto& p : params_) {
    Param<U>* q = out.Add(p->name, static_cast<int>(p->value.rows()), static_cast<int>(p->value.cols()),
                          p->init, p->init_scale, p->group);
    q->value = p->value.template cast<U>();
    q->grad = p->grad.template cast<U>();
  }
  return out;
}

template <typename T>
template <typename U>
bool ParamSet<T>::CopyValuesFrom(const ParamSet<U>& src) {
  std::vector<const Param<U>*> match;
  match.reserve(params_.size());
  for (const auto& p : params_) {
    const Param<U>* s = src.Find(p->name);
    if (s == nullptr || s->value.rows() != p->value.rows() || s->value.cols() != p->value.cols()) {
      return false;
    }
    match.push_back(s);
  }
  for (size_t i = 0; i < params_.size(); ++i) params_[i]->value = match[i]->value.template cast<T>();
  return true;
}

extern template class ParamSet<float>;
extern template class ParamSet<double>;

}  // namespace atena::model
