// The per-pair contact parameters, derived from the materials of the pair and its contact model
// (effective moduli or the linear stiffnesses, friction, damping ratios) and computed once at set-up, so
// that the contact loop only indexes a flat array. The models themselves: contact_model.hpp.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sigran/core/material.hpp"

namespace sigran {

// The contact models a pair can use (the registry of their names and closed forms: contact_model.hpp).
enum class ContactModel : std::int32_t {
  HertzMindlin = 0,         // Hertz normal, Mindlin tangential (the seed's eqs. 3-5)
  LinearSpringDashpot = 1,  // constant k_n and k_t (PFC's linear model)
};

// How the viscous damping of a pair is set.
enum class DampingModel {
  DampingRatio,          // beta given directly (seed eq. 4: beta = 1)
  RestitutionHertz,      // e given; beta from the exact damped-Hertz mapping (see restitution.hpp)
  RestitutionLiggghts,   // e given; beta from LIGGGHTS's hertz mapping (linear-spring formula)
};

struct PairInput {
  double sliding_friction = 0.0;  // mu_s
  double rolling_friction = 0.0;  // mu_r, a length in m
  DampingModel damping = DampingModel::DampingRatio;
  double damping_ratio = 0.0;  // beta, when damping == DampingRatio
  double restitution = 1.0;    // e, when damping is restitution-based
  ContactModel model = ContactModel::HertzMindlin;
  // N/m, the linear model's (unused by Hertz-Mindlin); tangential 0: 2/7 of the normal one, which gives
  // a solid sphere's tangential oscillation the normal one's period.
  double normal_stiffness = 0.0, tangential_stiffness = 0.0;
};

// Derived constants of one (material a, material b) pair.
struct PairParams {
  double effective_youngs = 0.0;  // E*, Pa
  double effective_shear = 0.0;   // G*, Pa
  double sliding_friction = 0.0;
  double rolling_friction = 0.0;  // m
  double damping_ratio_normal = 0.0;      // beta_n (c_n = 2 beta_n sqrt(m* k_s))
  double damping_ratio_tangential = 0.0;  // beta_t (c_t = 2 beta_t sqrt(m* k_t)); = beta_n but for LIGGGHTS mapping
  double normal_stiffness = 0.0;          // k_n, N/m: the linear model's
  double tangential_stiffness = 0.0;      // k_t, N/m: the linear model's
  std::int32_t model = 0;                 // ContactModel (an integer: checkpointed as raw bytes)
  std::int32_t unused = 0;                // the padding, zero, so that a checkpoint's bytes are defined
  ContactModel contact_model() const { return static_cast<ContactModel>(model); }
};

// The constants of one pair as the force loops use them, derived from PairParams by the pair's model
// (contact_model.cpp; never checkpointed: recomputed whenever a pair changes). Both models have a secant
// normal stiffness k_s = F_cn / dn and a tangential k_t in a fixed ratio, each a coefficient times a
// shape: sqrt(R* dn) for Hertz-Mindlin (K_n = 4/3 E* sqrt(R*), k_s = K_n sqrt(dn), k_t = 8 G* sqrt(R* dn),
// k_t / k_s = 6 G* / E*), 1 for the linear model. So c_t = 2 beta_t sqrt(m* k_t) is a constant times
// sqrt(m* k_s), and the contact law needs two square roots fewer per contact (the divider and
// square-root unit bound the pair loop).
struct PairConstants {
  PairParams params;
  double normal_stiffness_coefficient = 0.0;      // 4/3 E* (Pa; k_s = this sqrt(R* dn)), or k_n (N/m)
  double tangential_stiffness_coefficient = 0.0;  // 8 G* (Pa; k_t = this sqrt(R* dn)), or k_t (N/m)
  double normal_damping_per_sqrt_mk = 0.0;        // 2 beta_n: c_n = this sqrt(m* k_s)
  double tangential_damping_per_sqrt_mk = 0.0;    // 2 beta_t sqrt(k_t / k_s): c_t = this sqrt(m* k_s)
  double hertzian = 1.0;                          // 1: the stiffnesses grow as sqrt(R* dn); 0: constant
};

class PairTable {
 public:
  PairTable() = default;
  explicit PairTable(std::vector<Material> materials);

  void set(int a, int b, const PairInput& in);
  // Changes material a's elastic constants (shear_modulus 0: from E and nu), as a stiffness ramp during
  // sample preparation does; every pair keeps its friction and damping ratios.
  void set_elastic(int a, double youngs_modulus, double shear_modulus = 0.0);
  const PairParams& operator()(int a, int b) const { return params_[a * count_ + b]; }
  const PairConstants& constants(int a, int b) const { return constants_[a * count_ + b]; }
  const Material& material(int a) const { return materials_[a]; }
  const std::vector<Material>& materials() const { return materials_; }
  int count() const { return count_; }
  int find(const std::string& name) const;  // -1 when unknown
  // Checkpoints (binary_io.hpp): every material and pair parameter, bit for bit.
  template <class Writer>
  void save(Writer& out) const {
    out.template put<std::uint64_t>(materials_.size());
    for (const Material& m : materials_) {
      out.put(m.name);
      for (double x : {m.youngs_modulus, m.shear_modulus, m.poisson_ratio, m.density}) out.put(x);
    }
    out.put(params_);
    out.put(count_);
  }
  // layout: of the simulation checkpoint (5 and before: pairs of the Hertz-Mindlin model only).
  template <class Reader>
  void load(Reader& in, int layout) {
    materials_.resize(in.template get<std::uint64_t>());
    for (Material& m : materials_) {
      in.get(m.name);
      for (double* x : {&m.youngs_modulus, &m.shear_modulus, &m.poisson_ratio, &m.density}) in.get(*x);
    }
    if (layout >= 6) {
      in.get(params_);
      for (const PairParams& p : params_)
        if (p.model < 0 || p.model > 1) in.fail("unknown contact model");
    } else {
      struct HertzMindlinParams {  // PairParams before the contact models
        double effective_youngs, effective_shear, sliding_friction, rolling_friction, beta_n, beta_t;
      };
      std::vector<HertzMindlinParams> old;
      in.get(old);
      params_.assign(old.size(), PairParams{});
      for (std::size_t k = 0; k < old.size(); ++k) {
        const HertzMindlinParams& o = old[k];
        PairParams& p = params_[k];
        p.effective_youngs = o.effective_youngs, p.effective_shear = o.effective_shear;
        p.sliding_friction = o.sliding_friction, p.rolling_friction = o.rolling_friction;
        p.damping_ratio_normal = o.beta_n, p.damping_ratio_tangential = o.beta_t;
      }
    }
    in.get(count_);
    if (count_ < 0 || static_cast<std::size_t>(count_) != materials_.size() ||
        params_.size() != materials_.size() * materials_.size())
      in.fail("inconsistent material table");
    refresh_constants();
  }

 private:
  void set_effective_moduli(int a, int b, PairParams& p) const;
  void refresh_constants();
  std::vector<Material> materials_;
  std::vector<PairParams> params_;
  std::vector<PairConstants> constants_;  // of params_, same order
  int count_ = 0;
};

}  // namespace sigran
