// Contact-normal fabric tensors of a frame and their principal values (definitions in fabric.hpp), with
// the small Jacobi eigen-solver they need.
#include "sigran/micro/fabric.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace sigran {

using Mat3 = std::array<std::array<double, 3>, 3>;

SymmetricEigen symmetric_eigen(const Mat3& m) {
  Mat3 a = m;
  Mat3 v{};
  for (int k = 0; k < 3; ++k) v[k][k] = 1.0;
  const double scale = std::abs(a[0][0]) + std::abs(a[1][1]) + std::abs(a[2][2]) + std::abs(a[0][1]) +
                       std::abs(a[0][2]) + std::abs(a[1][2]);
  // Cyclic Jacobi (Numerical Recipes' rotation): each rotation zeroes one off-diagonal pair; convergence
  // is quadratic, a handful of sweeps reach round-off for 3x3.
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = std::abs(a[0][1]) + std::abs(a[0][2]) + std::abs(a[1][2]);
    if (off <= 1e-15 * scale || off == 0.0) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0.0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        // A <- J^T A J and V <- V J, J the identity but J_pp = J_qq = c, J_pq = s, J_qp = -s.
        for (int k = 0; k < 3; ++k) {  // columns p, q: A J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
        for (int k = 0; k < 3; ++k) {  // rows p, q: J^T (A J)
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        a[p][q] = a[q][p] = 0.0;  // exactly, by the choice of t
      }
    }
  }
  std::array<int, 3> order{0, 1, 2};
  std::sort(order.begin(), order.end(), [&](int i, int j) { return a[i][i] > a[j][j]; });
  SymmetricEigen e;
  for (int k = 0; k < 3; ++k) {
    const int c = order[static_cast<std::size_t>(k)];
    e.values[static_cast<std::size_t>(k)] = a[c][c];
    e.vectors[static_cast<std::size_t>(k)] = {v[0][c], v[1][c], v[2][c]};
  }
  e.vectors[2] = cross(e.vectors[0], e.vectors[1]);  // the same line; fixes the handedness
  return e;
}

namespace {

struct Accumulator {
  Mat3 sum{};
  std::size_t count = 0;
  void add(const Vec3& n) {
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) sum[i][j] += n[i] * n[j];
    ++count;
  }
  Fabric result() const {
    Fabric f;
    f.contacts = count;
    if (count == 0) {
      f.major_angle_xz_deg = std::numeric_limits<double>::quiet_NaN();
      return f;
    }
    double dev2 = 0.0;  // a_ij a_ij
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        f.tensor[i][j] = sum[i][j] / static_cast<double>(count);
        const double a = 7.5 * (f.tensor[i][j] - (i == j ? 1.0 / 3.0 : 0.0));
        dev2 += a * a;
      }
    }
    const SymmetricEigen e = symmetric_eigen(f.tensor);
    f.eigenvalues = e.values;
    f.directions = e.vectors;
    f.anisotropy = std::sqrt(1.5 * dev2);
    f.principal_difference = e.values[0] - e.values[2];
    f.major_angle_xz_deg =
        0.5 * std::atan2(2.0 * f.tensor[0][2], f.tensor[0][0] - f.tensor[2][2]) * 180.0 / std::numbers::pi;
    if (f.major_angle_xz_deg <= -90.0) f.major_angle_xz_deg += 180.0;  // atan2(-0, -x): keep (-90, 90]
    return f;
  }
};

}  // namespace

FabricReport fabric(const MicroFrame& frame) {
  FabricReport rep;
  double force_sum = 0.0;
  std::size_t pairs = 0;
  for (const ContactRecord& c : frame.contacts) {
    if (c.j < 0) continue;
    force_sum += c.normal_magnitude();
    ++pairs;
  }
  rep.mean_normal_force = pairs > 0 ? force_sum / static_cast<double>(pairs) : 0.0;
  Accumulator all, strong, weak;
  for (const ContactRecord& c : frame.contacts) {
    if (c.j < 0) continue;
    all.add(c.normal);
    (c.normal_magnitude() > rep.mean_normal_force ? strong : weak).add(c.normal);
  }
  rep.all = all.result();
  rep.strong = strong.result();
  rep.weak = weak.result();
  return rep;
}

}  // namespace sigran
