// Energy books of docs/physics.md. Cumulative terms are integrated every step by the solver; state terms
// (kinetic, stored elastic) are evaluated on demand. Closure:
//   W_b + W_g - (dE_kin + dE_el + D_slide + D_roll + D_damp),
// reported absolute and relative to W_b + W_g (all J).
#pragma once

namespace sigran {

struct EnergyBooks {  // cumulative since the start of the run
  double boundary_work = 0.0;  // work of the walls on the particles
  double gravity_work = 0.0;
  double sliding = 0.0;        // dissipated by Coulomb sliding
  double rolling = 0.0;        // dissipated by rolling resistance
  double damping = 0.0;        // dissipated by normal and tangential viscous damping
};

struct EnergyState {  // at one instant
  double kinetic_translational = 0.0;
  double kinetic_rotational = 0.0;
  double elastic_normal = 0.0;
  double elastic_tangential = 0.0;
  double kinetic() const { return kinetic_translational + kinetic_rotational; }
  double elastic() const { return elastic_normal + elastic_tangential; }
};

struct EnergyReport {
  EnergyBooks books;
  EnergyState now, initial;
  double input() const { return books.boundary_work + books.gravity_work; }
  double closure_error() const {
    return input() - ((now.kinetic() - initial.kinetic()) + (now.elastic() - initial.elastic()) +
                      books.sliding + books.rolling + books.damping);
  }
  // Relative to the work put in; falls back to the total energy for a closed conservative system.
  double relative_closure_error() const;
};

}  // namespace sigran
