// The keys of materials and contacts, each read by one function for both file kinds: a scenario's
// [[materials]] and [[interactions]] entries, a test file's [grain], [wall] and [contact] sections. A
// material's elastic constants and density; a contact's damping ratio or restitution with its mapping
// onto the damping (contact/restitution.hpp), checked against the contact model.
#pragma once

#include "sigran/contact/pair_table.hpp"
#include "sigran/io/toml_reader.hpp"

namespace sigran {

// youngs_modulus (Pa, > 0), poisson_ratio (in (-1, 0.5)), shear_modulus (Pa, >= 0; absent or 0: E / (2 (1
// + nu)) when E or nu is given) and density (kg/m^3, > 0). required: E, nu and the density must be given
// (a scenario's material); otherwise `m` holds the defaults (a test file's glass and steel).
void read_material_keys(const TableReader& t, Material& m, bool required);

// damping_ratio (beta >= 0; below 1 with the linear model) or restitution (in (0, 1]; above exp(-2) with
// the linear model) with restitution_model = "hertz" (the exact damped-Hertz mapping, default) or
// "liggghts" (LIGGGHTS's formula; Hertz-Mindlin only). required: exactly one of the two must be given;
// otherwise at most one, and `in` keeps its damping when neither is. Failures are ConfigErrors at the key.
void read_damping_keys(const TableReader& t, PairInput& in, bool required);

}  // namespace sigran
