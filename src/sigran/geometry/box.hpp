// A rectangular box of walls, faces pointing in: floor, x0, x1, y0, y1 and (optionally) a lid, in that
// order. Each face reaches `thickness` past the box edges so that the corners are closed.
#pragma once

#include <vector>

#include "sigran/geometry/wall.hpp"

namespace sigran {

// A fixed rectangular face: normal u x v (pointing at the particles), half sizes along u and v, solid
// `thickness` deep behind the face.
inline Wall wall_face(const char* name, Vec3 center, Vec3 u, Vec3 v, double half_u, double half_v, double thickness,
                      int material) {
  Wall w;
  w.name = name;
  w.center = center;
  w.u = u;
  w.v = v;
  w.n = cross(u, v);
  w.half_u = half_u;
  w.half_v = half_v;
  w.thickness = thickness;
  w.material = material;
  return w;
}

inline std::vector<Wall> box_walls(const Vec3& lo, const Vec3& hi, int material, double thickness, bool lid) {
  const Vec3 c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  auto face = [&](const char* name, Vec3 center, Vec3 u, Vec3 v, double half_u, double half_v) {
    return wall_face(name, center, u, v, half_u + thickness, half_v + thickness, thickness, material);
  };
  std::vector<Wall> walls = {
      face("floor", {c.x, c.y, lo.z}, {1, 0, 0}, {0, 1, 0}, h.x, h.y),
      face("x0", {lo.x, c.y, c.z}, {0, 1, 0}, {0, 0, 1}, h.y, h.z),
      face("x1", {hi.x, c.y, c.z}, {0, 0, 1}, {0, 1, 0}, h.z, h.y),
      face("y0", {c.x, lo.y, c.z}, {0, 0, 1}, {1, 0, 0}, h.z, h.x),
      face("y1", {c.x, hi.y, c.z}, {1, 0, 0}, {0, 0, 1}, h.x, h.z),
  };
  if (lid) walls.push_back(face("top", {c.x, c.y, hi.z}, {0, 1, 0}, {1, 0, 0}, h.y, h.x));
  return walls;
}

}  // namespace sigran
