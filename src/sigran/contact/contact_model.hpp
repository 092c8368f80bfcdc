// The contact models and their registry. A model is a row of `contact_models()`: its name in the
// configuration, its pair constants for the force kernel (contact_law.hpp), and its closed forms
// (elastic normal force and energy, critical time step), which the energy books, the micro-scale frames,
// the guards and the automatic time step call. Adding a model: its file of closed forms, one row here.
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "sigran/contact/hertz_normal.hpp"
#include "sigran/contact/linear_spring_dashpot.hpp"
#include "sigran/contact/pair_table.hpp"

namespace sigran {

struct ContactModelEntry {
  ContactModel id;
  std::string_view name;     // as written in a configuration's `model` key
  std::string_view summary;  // one line for errors and docs
  PairConstants (*constants)(const PairParams&);
  double (*elastic_normal_force)(const PairParams&, double r_eff, double overlap);  // N
  double (*elastic_energy)(const PairParams&, double r_eff, double overlap);        // J, of the normal spring
  // s, of a particle (radius, mass) of material `own` in this pair; the automatic step is a fraction of
  // the smallest over the particles and the pairs they can form.
  double (*critical_time_step)(const PairParams&, const Material& own, double radius, double mass);
};

std::span<const ContactModelEntry> contact_models();
const ContactModelEntry& contact_model(ContactModel id);
const ContactModelEntry* find_contact_model(std::string_view name);  // nullptr when unknown
std::string contact_model_names();  // "\"hertz_mindlin\" or \"linear\"", for errors

inline PairConstants pair_constants(const PairParams& p) {
  return contact_model(p.contact_model()).constants(p);
}
// The closed forms inline where they are summed over every contact (the energy books, the frames): the
// compiler then contracts them with the sums into fused multiply-adds as it did before the registry, so
// the books keep their bytes. The registry's rows give the same values one call away.
inline double elastic_normal_force(const PairParams& p, double r_eff, double overlap) {
  return p.contact_model() == ContactModel::LinearSpringDashpot
             ? linear::elastic_force(p.normal_stiffness, overlap)
             : hertz::elastic_force(hertz::stiffness_coefficient(p.effective_youngs, r_eff), overlap);
}
inline double elastic_normal_energy(const PairParams& p, double r_eff, double overlap) {
  return p.contact_model() == ContactModel::LinearSpringDashpot
             ? linear::elastic_energy(p.normal_stiffness, overlap)
             : hertz::elastic_energy(hertz::stiffness_coefficient(p.effective_youngs, r_eff), overlap);
}
inline double critical_time_step(const PairParams& p, const Material& own, double radius, double mass) {
  return contact_model(p.contact_model()).critical_time_step(p, own, radius, mass);
}

}  // namespace sigran
