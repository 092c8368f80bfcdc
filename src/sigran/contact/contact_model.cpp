// The registry of contact models (contact_model.hpp): one row per model, its functions from the
// model's own header of closed forms.
#include "sigran/contact/contact_model.hpp"

#include <array>
#include <cmath>

#include "sigran/contact/hertz_normal.hpp"
#include "sigran/contact/linear_spring_dashpot.hpp"

namespace sigran {

namespace {

PairConstants hertz_mindlin_constants(const PairParams& p) {
  PairConstants c;
  c.params = p;
  c.normal_stiffness_coefficient = 4.0 / 3.0 * p.effective_youngs;
  c.tangential_stiffness_coefficient = 8.0 * p.effective_shear;
  c.normal_damping_per_sqrt_mk = 2.0 * p.damping_ratio_normal;
  c.tangential_damping_per_sqrt_mk =  // E* = 0 (no material yet) would give 0/0
      p.effective_youngs > 0.0
          ? 2.0 * p.damping_ratio_tangential * std::sqrt(6.0 * p.effective_shear / p.effective_youngs)
          : 0.0;
  c.hertzian = 1.0;
  return c;
}

PairConstants linear_constants(const PairParams& p) {
  PairConstants c;
  c.params = p;
  c.normal_stiffness_coefficient = p.normal_stiffness;
  c.tangential_stiffness_coefficient = p.tangential_stiffness;
  c.normal_damping_per_sqrt_mk = 2.0 * p.damping_ratio_normal;
  c.tangential_damping_per_sqrt_mk =
      p.normal_stiffness > 0.0
          ? 2.0 * p.damping_ratio_tangential * std::sqrt(p.tangential_stiffness / p.normal_stiffness)
          : 0.0;
  c.hertzian = 0.0;
  return c;
}

constexpr std::array<ContactModelEntry, 2> kModels{{
    {ContactModel::HertzMindlin, "hertz_mindlin",
     "Hertz normal spring, Mindlin tangential spring, from the materials' E, nu (the seed's model)",
     hertz_mindlin_constants,
     [](const PairParams& p, double r_eff, double overlap) {
       return hertz::elastic_force(hertz::stiffness_coefficient(p.effective_youngs, r_eff), overlap);
     },
     [](const PairParams& p, double r_eff, double overlap) {
       return hertz::elastic_energy(hertz::stiffness_coefficient(p.effective_youngs, r_eff), overlap);
     },
     [](const PairParams&, const Material& own, double radius, double) {
       return rayleigh_time_step(radius, own);
     }},
    {ContactModel::LinearSpringDashpot, "linear",
     "linear springs of given normal_stiffness and tangential_stiffness (N/m), as PFC's linear model",
     linear_constants,
     [](const PairParams& p, double, double overlap) {
       return linear::elastic_force(p.normal_stiffness, overlap);
     },
     [](const PairParams& p, double, double overlap) {
       return linear::elastic_energy(p.normal_stiffness, overlap);
     },
     [](const PairParams& p, const Material&, double, double mass) {
       return linear::critical_time_step(mass, p.normal_stiffness, p.tangential_stiffness);
     }},
}};

}  // namespace

std::span<const ContactModelEntry> contact_models() { return kModels; }

const ContactModelEntry& contact_model(ContactModel id) {
  for (const ContactModelEntry& m : kModels)
    if (m.id == id) return m;
  return kModels[0];  // PairTable::load refuses an unknown model, PairTable::set takes only these
}

const ContactModelEntry* find_contact_model(std::string_view name) {
  for (const ContactModelEntry& m : kModels)
    if (m.name == name) return &m;
  return nullptr;
}

std::string contact_model_names() {
  std::string s;
  for (std::size_t k = 0; k < kModels.size(); ++k)
    s += (k == 0 ? "\"" : k + 1 == kModels.size() ? " or \"" : ", \"") + std::string(kModels[k].name) + "\"";
  return s;
}

}  // namespace sigran
