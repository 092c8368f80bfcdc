// The smallest direct shear sample the tests shear: a 20 mm x 10 mm periodic slice, lower half 6 mm, a
// bed 12 mm high of the paper's beads doubled (1-4 mm, about 500 of them), softened to E = 5e8 Pa and
// poured at 5e6 Pa with friction 0.05 (a dense sample). Each test sets the displacement it shears.
#pragma once

#include "sigran/shear/direct_shear.hpp"

namespace sigran::test {

inline DirectShearSpec tiny_shear_box(double shear_displacement, double record_interval) {
  DirectShearSpec s;
  s.length = 0.02;
  s.width = 0.01;
  s.periodic_width = true;
  s.lower_height = 0.006;
  s.sample_height = 0.012;
  s.size_scale = 2.0;
  s.grain.youngs_modulus = 5e8;
  s.grain.shear_modulus = 0.0;
  s.deposition_youngs_modulus = 5e6;
  s.deposition_friction = 0.05;
  s.shear_displacement = shear_displacement;
  s.record_interval = record_interval;
  return s;
}

}  // namespace sigran::test
