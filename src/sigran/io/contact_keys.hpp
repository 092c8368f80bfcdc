// The damping keys of a contact's configuration, read by one function for both file kinds: a scenario's
// [[interactions]] entries and a test file's [contact] section. Either a damping ratio or a restitution
// with its mapping onto the damping (contact/restitution.hpp), checked against the contact model.
#pragma once

#include "sigran/contact/pair_table.hpp"
#include "sigran/io/toml_reader.hpp"

namespace sigran {

// damping_ratio (beta >= 0; below 1 with the linear model) or restitution (in (0, 1]; above exp(-2) with
// the linear model) with restitution_model = "hertz" (the exact damped-Hertz mapping, default) or
// "liggghts" (LIGGGHTS's formula; Hertz-Mindlin only). required: exactly one of the two must be given;
// otherwise at most one, and `in` keeps its damping when neither is. Failures are ConfigErrors at the key.
void read_damping_keys(const TableReader& t, PairInput& in, bool required);

}  // namespace sigran
