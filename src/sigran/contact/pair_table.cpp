// Pair table: effective moduli, the linear model's stiffnesses and damping ratios for every material pair.
#include "sigran/contact/pair_table.hpp"

#include <cmath>
#include <stdexcept>

#include "sigran/contact/contact_model.hpp"
#include "sigran/contact/linear_spring_dashpot.hpp"
#include "sigran/contact/restitution.hpp"

namespace sigran {

void PairTable::refresh_constants() {
  constants_.resize(params_.size());
  for (std::size_t k = 0; k < params_.size(); ++k) constants_[k] = pair_constants(params_[k]);
}

PairTable::PairTable(std::vector<Material> materials)
    : materials_(std::move(materials)), count_(static_cast<int>(materials_.size())) {
  for (auto& m : materials_)
    if (m.shear_modulus <= 0.0) m.shear_modulus = m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio));
  params_.resize(static_cast<std::size_t>(count_) * count_);
  for (int a = 0; a < count_; ++a)
    for (int b = 0; b < count_; ++b) set(a, b, PairInput{});
  refresh_constants();
}

void PairTable::set_effective_moduli(int a, int b, PairParams& p) const {
  const Material& ma = materials_.at(a);
  const Material& mb = materials_.at(b);
  p.effective_youngs = 1.0 / ((1.0 - ma.poisson_ratio * ma.poisson_ratio) / ma.youngs_modulus +
                              (1.0 - mb.poisson_ratio * mb.poisson_ratio) / mb.youngs_modulus);
  p.effective_shear =
      1.0 / ((2.0 - ma.poisson_ratio) / ma.shear_modulus + (2.0 - mb.poisson_ratio) / mb.shear_modulus);
}

void PairTable::set_elastic(int a, double youngs_modulus, double shear_modulus) {
  if (!(youngs_modulus > 0.0)) throw std::invalid_argument("Young's modulus must be positive");
  Material& m = materials_.at(a);
  m.youngs_modulus = youngs_modulus;
  m.shear_modulus = shear_modulus > 0.0 ? shear_modulus : youngs_modulus / (2.0 * (1.0 + m.poisson_ratio));
  for (int b = 0; b < count_; ++b) {
    set_effective_moduli(a, b, params_[a * count_ + b]);
    params_[b * count_ + a] = params_[a * count_ + b];
  }
  refresh_constants();
}

void PairTable::set(int a, int b, const PairInput& in) {
  PairParams p;
  set_effective_moduli(a, b, p);
  p.sliding_friction = in.sliding_friction;
  p.rolling_friction = in.rolling_friction;
  p.model = static_cast<std::int32_t>(contact_model(in.model).id);
  if (in.model == ContactModel::LinearSpringDashpot) {
    if (!(in.normal_stiffness > 0.0))
      throw std::invalid_argument("linear contact: normal stiffness must be positive");
    if (!(in.tangential_stiffness >= 0.0))
      throw std::invalid_argument("linear contact: tangential stiffness must not be negative");
    p.normal_stiffness = in.normal_stiffness;
    p.tangential_stiffness =
        in.tangential_stiffness > 0.0 ? in.tangential_stiffness : 2.0 / 7.0 * in.normal_stiffness;
    // The restitution of the linear model's own (no-tension) dashpot, whatever mapping was named.
    p.damping_ratio_normal = p.damping_ratio_tangential =
        in.damping == DampingModel::DampingRatio ? in.damping_ratio
                                                 : linear::damping_ratio_from_restitution(in.restitution);
    params_[a * count_ + b] = p;
    params_[b * count_ + a] = p;
    refresh_constants();
    return;
  }
  switch (in.damping) {
    case DampingModel::DampingRatio:
      p.damping_ratio_normal = p.damping_ratio_tangential = in.damping_ratio;
      break;
    case DampingModel::RestitutionHertz:
      p.damping_ratio_normal = p.damping_ratio_tangential = damping_ratio_from_restitution(in.restitution);
      break;
    case DampingModel::RestitutionLiggghts: {
      const DampingRatios r = liggghts_damping_ratios(in.restitution);
      p.damping_ratio_normal = r.normal;
      p.damping_ratio_tangential = r.tangential;
      break;
    }
  }
  params_[a * count_ + b] = p;
  params_[b * count_ + a] = p;
  refresh_constants();
}

int PairTable::find(const std::string& name) const {
  for (int i = 0; i < count_; ++i)
    if (materials_[i].name == name) return i;
  return -1;
}

}  // namespace sigran
