// A material: its elastic constants and density. What a pair of materials gives a contact (effective
// moduli, friction, damping) is the contact model's business: sigran/contact/pair_table.hpp.
#pragma once

#include <string>

namespace sigran {

struct Material {
  std::string name;
  double youngs_modulus = 0.0;  // Pa
  double shear_modulus = 0.0;   // Pa (given, or E / (2 (1 + nu)))
  double poisson_ratio = 0.0;
  double density = 0.0;  // kg/m^3
};

}  // namespace sigran
