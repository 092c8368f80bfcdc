// The per-pair contact parameters of the Hertz-Mindlin model, derived from the materials of the pair
// (effective moduli, friction, damping ratios) and computed once at set-up, so that the contact loop only
// indexes a flat array.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sigran/core/material.hpp"

namespace sigran {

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
};

// Derived constants of one (material a, material b) pair.
struct PairParams {
  double effective_youngs = 0.0;  // E*, Pa
  double effective_shear = 0.0;   // G*, Pa
  double sliding_friction = 0.0;
  double rolling_friction = 0.0;  // m
  double damping_ratio_normal = 0.0;      // beta_n (c_n = 2 beta_n sqrt(m* k_s))
  double damping_ratio_tangential = 0.0;  // beta_t (c_t = 2 beta_t sqrt(m* k_t)); = beta_n but for LIGGGHTS mapping
};

// The constants of one pair as the force loops use them, derived from PairParams (never checkpointed:
// recomputed whenever a pair changes). With K_n = 4/3 E* sqrt(R*) and k_t = 8 G* sqrt(R* dn), the Hertz
// secant stiffness k_s = K_n sqrt(dn) and k_t share sqrt(R*) and sqrt(dn), and k_t / k_s = 6 G* / E* is a
// constant of the pair: so c_t = 2 beta_t sqrt(m* k_t) is a constant times sqrt(m* k_s). The contact law
// then needs two square roots fewer per contact (the divider and square-root unit bound the pair loop).
struct PairConstants {
  PairParams params;
  double normal_stiffness_per_sqrt_r = 0.0;      // 4/3 E*, Pa: K_n = this sqrt(R*)
  double tangential_stiffness_per_sqrt_r = 0.0;  // 8 G*, Pa: k_t = this sqrt(R* dn)
  double normal_damping_per_sqrt_mk = 0.0;       // 2 beta_n: c_n = this sqrt(m* k_s)
  double tangential_damping_per_sqrt_mk = 0.0;   // 2 beta_t sqrt(6 G* / E*): c_t = this sqrt(m* k_s)
};
PairConstants pair_constants(const PairParams& p);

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
  template <class Reader>
  void load(Reader& in) {
    materials_.resize(in.template get<std::uint64_t>());
    for (Material& m : materials_) {
      in.get(m.name);
      for (double* x : {&m.youngs_modulus, &m.shear_modulus, &m.poisson_ratio, &m.density}) in.get(*x);
    }
    in.get(params_);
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
