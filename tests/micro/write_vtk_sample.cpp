// Writes a small hand-built micro-scale frame with the VTK writer (particles, contacts, walls, a .pvd,
// an empty contact network and a 100 000-particle frame) plus expected.json recording every value put in,
// for check_vtk.py to compare against what VTK's own reader gets back (ctest, tests/CMakeLists.txt).
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "sigran/micro/frame.hpp"
#include "sigran/micro/vtk_writer.hpp"

namespace fs = std::filesystem;
using namespace sigran;

namespace {

// Distinct, non-round values in every slot, so that a swapped or shifted array cannot pass.
MicroFrame sample_frame() {
  MicroFrame f;
  f.state = 'B';
  f.time = 0.123456789012345678;
  f.shear_displacement = 1.2345678901234567e-3;
  f.length = 0.06;
  f.width = 0.06;
  f.lower_height = 0.02;
  const int n = 7;
  for (int k = 0; k < n; ++k) {
    const double x = k + 1.0;
    f.position.push_back({1e-3 * x + 1e-5 * std::sin(x), 2e-3 * x + 3e-4, 5e-4 * x * x + 1e-6 / x});
    f.velocity.push_back({std::cos(x) * 1e-2, -std::sin(2 * x) * 3e-3, 1e-4 / x});
    f.angular_velocity.push_back({10 * std::sin(3 * x), -7.5 / x, 0.25 * x});
    f.rotation.push_back({0.1 * std::sin(x), 0.2 * std::cos(x), -0.05 * x});
    f.radius.push_back(1e-3 * (1.0 + 0.1 * x + 1e-9 * x * x));
    f.mass.push_back(2650.0 * 4.1887902047863905 * std::pow(f.radius.back(), 3));
    f.coordination.push_back(0);
    f.dissipated_sliding.push_back(1e-7 * x * std::sqrt(x));
    f.dissipated_rolling.push_back(3e-8 / x);
    f.sliding_rate.push_back(2e-6 * std::exp(-x));
    f.rotational_energy.push_back(5e-9 * x * x + 1e-12);
  }

  // Walls: the floor (right-handed axes), a side wall whose axes are left-handed (u x v = -n) and one
  // rotated off every axis, so that the box corners and the outward quads are tested in general.
  f.walls.push_back({"floor", {0.03, 0.03, 0.0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 0.035, 0.031, 0.004});
  f.walls.push_back({"side", {0.0, 0.03, 0.02}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, 0.032, 0.021, 0.0025});
  f.walls.push_back({"tilted",
                     {0.01, -0.02, 0.05},
                     {1.0 / 3, 2.0 / 3, 2.0 / 3},
                     {2.0 / 3, 1.0 / 3, -2.0 / 3},
                     {-2.0 / 3, 2.0 / 3, -1.0 / 3},
                     0.0123,
                     0.0077,
                     0.0031});

  const auto contact = [&f](int i, int j, bool sliding, double s) {
    ContactRecord c;
    c.i = i;
    c.j = j;
    c.point_i = f.position[i];
    c.point_j = j >= 0 ? f.position[j] : f.position[i] - Vec3{0.0, 0.0, f.radius[i]};
    const Vec3 d = c.point_i - c.point_j;
    c.normal = d * (1.0 / norm(d));
    c.normal_force = c.normal * (12.5 * s);
    c.tangential_force =
        Vec3{0.3 * s, -0.2 * s, 0.0} - c.normal * dot(Vec3{0.3 * s, -0.2 * s, 0.0}, c.normal);
    c.sliding = sliding;
    ++f.coordination[i];
    if (j >= 0) ++f.coordination[j];
    f.contacts.push_back(c);
  };
  contact(0, 1, false, 1.0);
  contact(1, 2, true, 1.7);
  contact(2, -2, false, 2.3);  // particle 2 on wall 1
  contact(3, 4, false, 0.9);
  contact(6, 5, false, 3.1);
  return f;
}

std::string num(double x) { return fmt::format("{:.17g}", x); }
std::string num(std::int32_t x) { return fmt::format("{}", x); }

// Appends piece by piece: GCC 12 at -O3 flags `"[" + std::string` with a false -Wrestrict.
template <class T>
std::string list(const std::vector<T>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (k) out += ", ";
    out += num(v[k]);
  }
  out += "]";
  return out;
}
std::string list(const Vec3& v) { return fmt::format("[{}, {}, {}]", num(v.x), num(v.y), num(v.z)); }
std::string list(const std::vector<Vec3>& v) {
  std::string out = "[";
  for (std::size_t k = 0; k < v.size(); ++k) {
    if (k) out += ", ";
    out += list(v[k]);
  }
  out += "]";
  return out;
}

// {"type": ..., "components": ..., "values": [...]}, flattened tuples as VTK stores them.
template <class T>
std::string entry(std::string_view type, const std::vector<T>& v) {
  return fmt::format("{{\"type\": \"{}\", \"components\": 1, \"values\": {}}}", type, list(v));
}
std::string entry(const std::vector<Vec3>& v) {
  std::vector<double> flat;
  for (const Vec3& a : v) flat.insert(flat.end(), {a.x, a.y, a.z});
  return fmt::format("{{\"type\": \"Float64\", \"components\": 3, \"values\": {}}}", list(flat));
}

std::string expected_json(const MicroFrame& f, const std::vector<PvdEntry>& pvd, std::size_t big) {
  std::vector<double> angle, speed;
  for (std::size_t k = 0; k < f.size(); ++k) {
    angle.push_back(norm(f.rotation[k]));
    speed.push_back(norm(f.velocity[k]));
  }
  std::vector<Vec3> fn, ft, pi, pj;
  std::vector<double> fnm, ftm, fm;
  std::vector<std::int32_t> sliding, ci, cj;
  for (const ContactRecord& c : f.contacts) {
    fn.push_back(c.normal_force);
    ft.push_back(c.tangential_force);
    pi.push_back(c.point_i);
    pj.push_back(c.point_j);
    fnm.push_back(c.normal_magnitude());
    ftm.push_back(c.tangential_magnitude());
    fm.push_back(norm(c.normal_force + c.tangential_force));
    sliding.push_back(c.sliding ? 1 : 0);
    ci.push_back(c.i);
    cj.push_back(c.j);
  }
  std::string j = "{\n";
  j +=
      fmt::format("  \"time\": {},\n  \"shear_displacement\": {},\n", num(f.time), num(f.shear_displacement));
  j += "  \"particles\": {\n    \"file\": \"particles.vtp\",\n";
  j += fmt::format("    \"count\": {},\n    \"points\": {},\n    \"point_data\": {{\n", f.size(),
                   list(f.position));
  const std::vector<std::pair<std::string, std::string>> pd{
      {"radius", entry("Float64", f.radius)},
      {"velocity", entry(f.velocity)},
      {"angular_velocity", entry(f.angular_velocity)},
      {"rotation", entry(f.rotation)},
      {"rotation_angle", entry("Float64", angle)},
      {"coordination", entry("Int32", f.coordination)},
      {"dissipated_sliding", entry("Float64", f.dissipated_sliding)},
      {"dissipated_rolling", entry("Float64", f.dissipated_rolling)},
      {"sliding_rate", entry("Float64", f.sliding_rate)},
      {"rotational_energy", entry("Float64", f.rotational_energy)},
      {"speed", entry("Float64", speed)},
  };
  for (std::size_t k = 0; k < pd.size(); ++k)
    j += fmt::format("      \"{}\": {}{}\n", pd[k].first, pd[k].second, k + 1 < pd.size() ? "," : "");
  j += "    }\n  },\n";
  j += "  \"contacts\": {\n    \"file\": \"contacts.vtp\",\n    \"empty_file\": \"contacts_empty.vtp\",\n";
  j += fmt::format("    \"count\": {},\n    \"point_i\": {},\n    \"point_j\": {},\n    \"cell_data\": {{\n",
                   f.contacts.size(), list(pi), list(pj));
  const std::vector<std::pair<std::string, std::string>> cd{
      {"normal_force", entry(fn)},
      {"tangential_force", entry(ft)},
      {"normal_force_magnitude", entry("Float64", fnm)},
      {"tangential_force_magnitude", entry("Float64", ftm)},
      {"force_magnitude", entry("Float64", fm)},
      {"sliding", entry("UInt8", sliding)},
      {"particle_i", entry("Int32", ci)},
      {"particle_j", entry("Int32", cj)},
  };
  for (std::size_t k = 0; k < cd.size(); ++k)
    j += fmt::format("      \"{}\": {}{}\n", cd[k].first, cd[k].second, k + 1 < cd.size() ? "," : "");
  j += "    }\n  },\n";
  j += "  \"walls\": {\n    \"file\": \"walls.vtp\",\n    \"boxes\": [\n";
  for (std::size_t k = 0; k < f.walls.size(); ++k) {
    const WallRecord& w = f.walls[k];
    j += fmt::format(
        "      {{\"center\": {}, \"u\": {}, \"v\": {}, \"n\": {}, \"half_u\": {}, \"half_v\": {}, "
        "\"thickness\": {}}}{}\n",
        list(w.center), list(w.u), list(w.v), list(w.n), num(w.half_u), num(w.half_v), num(w.thickness),
        k + 1 < f.walls.size() ? "," : "");
  }
  j += "    ]\n  },\n";
  j += "  \"pvd\": {\n    \"file\": \"frames.pvd\",\n    \"entries\": [\n";
  for (std::size_t k = 0; k < pvd.size(); ++k)
    j += fmt::format("      {{\"timestep\": {}, \"part\": {}, \"file\": \"{}\", \"name\": \"{}\"}}{}\n",
                     num(pvd[k].timestep), pvd[k].part, pvd[k].file, pvd[k].name,
                     k + 1 < pvd.size() ? "," : "");
  j += "    ]\n  },\n";
  j += fmt::format("  \"big\": {{\"file\": \"big_particles.vtp\", \"count\": {}}}\n}}\n", big);
  return j;
}

MicroFrame big_frame(std::size_t n) {
  MicroFrame f;
  f.time = 2.5;
  f.shear_displacement = 4e-3;
  for (std::size_t k = 0; k < n; ++k) {
    const double x = static_cast<double>(k);
    f.position.push_back({1e-4 * x, 2e-4 * x, 3e-4 * x});
    f.velocity.push_back({x, -x, 0.5 * x});
    f.angular_velocity.push_back({0.0, 0.0, x});
    f.rotation.push_back({0.0, x, 0.0});
    f.radius.push_back(1e-3 + 1e-9 * x);
    f.mass.push_back(1.0);
    f.coordination.push_back(static_cast<std::int32_t>(k % 13));
    f.dissipated_sliding.push_back(x);
    f.dissipated_rolling.push_back(2 * x);
    f.sliding_rate.push_back(3 * x);
    f.rotational_energy.push_back(4 * x);
  }
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: write_vtk_sample OUT_DIR\n";
    return 2;
  }
  try {
    const fs::path dir = argv[1];
    fs::create_directories(dir);
    const MicroFrame f = sample_frame();
    write_particles_vtp(dir / "particles.vtp", f);
    write_contacts_vtp(dir / "contacts.vtp", f);
    write_walls_vtp(dir / "walls.vtp", f);
    MicroFrame no_contacts = f;
    no_contacts.contacts.clear();
    write_contacts_vtp(dir / "contacts_empty.vtp", no_contacts);
    // The name needs escaping: the collection must stay well-formed XML whatever the caller passes.
    const std::vector<PvdEntry> pvd{{f.time, 0, "particles.vtp", "particles"},
                                    {f.time, 1, "contacts.vtp", "contacts"},
                                    {f.time, 2, "walls.vtp", "walls <box & lid>"}};
    write_pvd(dir / "frames.pvd", pvd);

    const std::size_t big = 100000;
    const MicroFrame b = big_frame(big);
    const auto t0 = std::chrono::steady_clock::now();
    write_particles_vtp(dir / "big_particles.vtp", b);
    const std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;

    std::ofstream out(dir / "expected.json");
    out << expected_json(f, pvd, big);
    if (!out) throw std::runtime_error("cannot write " + (dir / "expected.json").string());
    std::cout << fmt::format("wrote the sample frame to {} ({} particles in {:.3f} s)\n", dir.string(), big,
                             dt.count());
  } catch (const std::exception& e) {
    std::cerr << "write_vtk_sample: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
