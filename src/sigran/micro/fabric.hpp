// The contact-normal fabric of a frame: the fabric tensor of the particle-particle contacts, its
// principal values and directions, its anisotropy and the orientation of its major direction in the
// shearing plane x-z; for all contacts and separately for the strong and the weak force network.
#pragma once

#include <array>
#include <cstddef>

#include "sigran/core/vec3.hpp"
#include "sigran/micro/frame.hpp"

namespace sigran {

// Eigen-decomposition of a symmetric 3x3 matrix (cyclic Jacobi rotations, to round-off): eigenvalues in
// descending order, unit eigenvectors to match (a right-handed set).
struct SymmetricEigen {
  std::array<double, 3> values{};
  std::array<Vec3, 3> vectors{};
};
SymmetricEigen symmetric_eigen(const std::array<std::array<double, 3>, 3>& a);

// Definitions, over a set of Nc particle-particle contacts (j >= 0; wall contacts are left out) with unit
// normals n:
//  - tensor: F_ij = (1/Nc) sum n_i n_j (trace 1; 1/3 of the identity for isotropic normals).
//  - eigenvalues F1 >= F2 >= F3 with their directions.
//  - anisotropy: a = sqrt(3/2 a_ij a_ij) with the deviatoric fabric a_ij = 15/2 (F_ij - delta_ij / 3),
//    the second-order coefficient of the normal density E(n) = (1 + a_ij n_i n_j) / (4 pi), for which
//    F = I/3 + (2/15) a (the 3D counterpart of Rothenburg and Bathurst's 1989 2D a = 2 (F1 - F2)).
//    Invariant; 0 for isotropic normals; a1 - a3 of a_ij when a_ij is axisymmetric; 7.5 when every
//    normal is on one line.
//  - principal_difference: F1 - F3, the simpler measure several DEM papers quote (0..1).
//  - major_angle_xz_deg: the major principal direction of the x-z part of F (F_xx, F_xz, F_zz), in
//    degrees from +x towards +z, in (-90, 90]: theta = atan2(2 F_xz, F_xx - F_zz) / 2. Measured in the
//    plane rather than from the 3D major direction so that it stays defined when that direction leans
//    out of the plane. With the lower half moving along +x, shear compresses the sample along +45 deg
//    (x and z increasing together): the normals, and the strong chains, lean that way.
// An empty set gives a zero tensor, anisotropies 0 and angle NaN.
struct Fabric {
  std::array<std::array<double, 3>, 3> tensor{};
  std::array<double, 3> eigenvalues{};
  std::array<Vec3, 3> directions{};
  double anisotropy = 0.0;
  double principal_difference = 0.0;
  double major_angle_xz_deg = 0.0;
  std::size_t contacts = 0;
};

// all: every particle-particle contact; strong: those with a normal force above mean_normal_force (the
// mean |normal force| over the particle-particle contacts of the frame), weak: the others. The major
// direction of the strong fabric in x-z (strong.major_angle_xz_deg) is the mean orientation of the strong
// force chains.
struct FabricReport {
  Fabric all, strong, weak;
  double mean_normal_force = 0.0;  // N
};

FabricReport fabric(const MicroFrame& frame);

}  // namespace sigran
