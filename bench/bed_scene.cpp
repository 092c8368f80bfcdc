// Preparation of the dense_bed scene: random placement in a tall cloud, pour at E = 1e6 Pa until at rest,
// stiffness raised to 6.89e10 Pa in stages of at most x1.3 with 600 steps each, relaxation at real values
// until the contact count holds;
// the bed CSV that caches it (and carries it to LIGGGHTS).
#include "bed_scene.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "sigran/core/generate.hpp"
#include "sigran/core/size_distribution.hpp"
#include "sigran/geometry/box.hpp"
#include "sigran/prepare/settle.hpp"

namespace sigran::bench {

namespace {

constexpr double kGlassE = 6.89e10, kGlassG = 2.96e10;

// Number-mean bead volume of the seed distribution, m^3 (sampled, so that the box follows the PSD).
double mean_volume() {
  const SizeDistribution psd = SizeDistribution::seed_glass_beads();
  std::mt19937_64 rng(99);
  double sum = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) sum += std::pow(psd.sample_diameter(rng), 3);
  return std::numbers::pi / 6.0 * sum / n;
}

Simulation empty_box(const Vec3& box, double youngs, const BedPhysics& physics) {
  Simulation sim;
  const double shear = youngs == kGlassE ? physics.shear_modulus : 0.0;
  sim.pairs = PairTable({Material{"glass", youngs, shear, 0.21, 2450.0}, Material{"steel", 2.0e11, 0.0, 0.3, 7850.0}});
  PairInput beads;
  beads.sliding_friction = 0.2;
  beads.rolling_friction = physics.rolling_friction;
  if (physics.restitution_liggghts) {
    beads.damping = DampingModel::RestitutionLiggghts;
    beads.restitution = physics.restitution;
  } else {
    beads.damping_ratio = 1.0;
  }
  PairInput wall = beads;
  wall.sliding_friction = 0.3;
  sim.set_pair(0, 0, beads);
  sim.set_pair(0, 1, wall);
  sim.walls = box_walls({0, 0, 0}, box, 1, 2e-3, true);
  sim.domain.lo = {-3e-3, -3e-3, -3e-3};
  sim.domain.hi = box + Vec3{3e-3, 3e-3, 3e-3};
  sim.gravity = {0, 0, -9.81};
  return sim;
}

void log(const char* msg) { std::fprintf(stderr, "dense_bed: %s\n", msg); }

}  // namespace

double bed_width(std::size_t count) {
  // Settled at a solid fraction of about 0.62, height h = V / (0.62 w^2); w = 1.5 h.
  const double volume = static_cast<double>(count) * mean_volume();
  return std::cbrt(1.5 * 1.5 * volume / 0.62);
}

Bed dense_bed_data(const BedSpec& spec, const std::string& cache) {
  const double w = bed_width(spec.count);
  const double cloud_height = static_cast<double>(spec.count) * mean_volume() / (0.15 * w * w);
  std::ifstream in(cache);
  if (!in) {
    char msg[256];
    std::snprintf(msg, sizeof msg, "preparing %zu beads in a %.1f mm box (cached in %s); minutes", spec.count, w * 1e3,
                  cache.c_str());
    log(msg);
    Simulation pour = empty_box({w, w, cloud_height + 4e-3}, spec.pour_youngs, BedPhysics::paper());
    PlacementRequest req;
    req.lo = {1e-6, 1e-6, 1e-6};
    req.hi = {w - 1e-6, w - 1e-6, cloud_height + 3e-3};
    req.count = spec.count;
    req.seed = spec.seed;
    // The largest beads exclude about 30 times their volume at the cloud's 0.15: a 100 000-bead cloud met
    // one that 2000 tries could not place (94 985 placed). More tries change nothing where 2000 sufficed.
    req.max_attempts_per_sphere = 100000;
    const SizeDistribution psd = SizeDistribution::seed_glass_beads();
    req.radius_min = 0.5 * psd.min_diameter();  // bounds for the placement grid
    req.radius_max = 0.5 * psd.max_diameter();
    const Placement pl = place_spheres(req, [&](std::mt19937_64& rng) { return 0.5 * psd.sample_diameter(rng); });
    if (!pl.complete)
      throw std::runtime_error("dense_bed: the cloud region is too small for the beads (" +
                               std::to_string(pl.position.size()) + " of " + std::to_string(spec.count) + " placed)");
    for (std::size_t i = 0; i < pl.position.size(); ++i) pour.particles.add(pl.position[i], {}, {}, pl.radius[i], 2450.0, 0);
    pour.initialise();
    RestCriterion rest;
    // A soft bed creeps at E_kin / released ~ 1e-5 long after it has formed (measured, 20 000 beads):
    // stop the pour there; the stiffening stages and the relaxation at real stiffness follow.
    rest.kinetic_ratio = 2e-5;
    rest.min_time = 0.1;
    rest.max_time = 2.0;
    rest.check_interval = 2000;
    const SettleResult poured = settle(pour, rest, [](const SettleResult& r) {
      std::fprintf(stderr, "\rdense_bed: pour t = %.3f s, E_kin / released = %.2e   ", r.time, r.kinetic / r.released);
    });
    std::fprintf(stderr, "\n");
    if (!poured.at_rest) log("warning: the soft pour did not reach rest by 2 s; stiffening anyway");
    ramp_stiffness(pour, 0, kGlassE, 1.3, 600, [](int stage, double youngs) {
      std::fprintf(stderr, "\rdense_bed: stiffening, stage %d, E = %.3g Pa   ", stage, youngs);
    });
    std::fprintf(stderr, "\n");
    // Relaxation at real stiffness. The stiffening leaves the bed ringing, and at gravity's nanometre
    // overlaps a ringing bed's contacts open and shut: the 100 000-bead bed of 2026-12-15/18 was cut
    // after 5 000 steps with 0.72 contacts per bead; 20 000 steps more brought it to 4.3, 40 000 to
    // 4.5 (six times the contacts the force loop evaluates). Rounds of 5 000 steps until the contact count moves by less than 2 %
    // over a round (40 000 steps at most).
    std::size_t contacts = 0;
    for (int round = 1; round <= 8; ++round) {
      pour.run(5000);
      const std::size_t now = pour.contact_count();
      std::fprintf(stderr, "dense_bed: relaxing at real stiffness, %d steps, %zu contacts\n", 5000 * round, now);
      const double change = std::fabs(static_cast<double>(now) - static_cast<double>(contacts));
      if (round > 1 && change < 0.02 * static_cast<double>(now)) break;
      contacts = now;
    }
    const EnergyReport e = pour.energy_report();
    std::fprintf(stderr, "dense_bed: prepared, E_kin / released = %.2e, %zu contacts\n",
                 e.now.kinetic() / e.books.gravity_work, pour.contact_count());
    Bed bed;
    bed.box = {w, w, 0.0};
    for (std::size_t i = 0; i < pour.particles.size(); ++i) {
      bed.position.push_back(pour.particles.position[i]);
      bed.radius.push_back(pour.particles.radius[i]);
      bed.box.z = std::max(bed.box.z, pour.particles.position[i].z + pour.particles.radius[i] + 2e-3);
    }
    write_bed(bed, cache, false);
  }
  return read_bed(cache);
}

Simulation dense_bed(const BedSpec& spec, const std::string& cache) {
  return bed_simulation(dense_bed_data(spec, cache), BedPhysics::paper());
}

Simulation bed_simulation(const Bed& bed, const BedPhysics& physics) {
  Simulation sim = empty_box(bed.box, kGlassE, physics);
  for (std::size_t i = 0; i < bed.position.size(); ++i)
    sim.particles.add(bed.position[i], i < bed.velocity.size() ? bed.velocity[i] : Vec3{},
                      i < bed.angular_velocity.size() ? bed.angular_velocity[i] : Vec3{}, bed.radius[i], 2450.0, 0);
  return sim;
}

Bed read_bed(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the bed file");
  Bed bed;
  bool box_given = false;
  std::string line;
  std::size_t line_no = 0;
  auto bad = [&](const std::string& why) { return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + why); };
  while (std::getline(in, line)) {
    ++line_no;
    if (line.rfind("# box", 0) == 0) {
      std::istringstream row(line.substr(5));
      if (!(row >> bed.box.x >> bed.box.y >> bed.box.z) || !(bed.box.x > 0 && bed.box.y > 0 && bed.box.z > 0))
        throw bad("'# box LX LY LZ' needs three positive lengths (m)");
      box_given = true;
      continue;
    }
    if (line.empty() || line[0] == '#' || line[0] == 'x') continue;  // comments, the header
    std::vector<double> v;
    std::istringstream row(line);
    std::string cell;
    while (std::getline(row, cell, ',')) {
      double x = 0.0;
      const char* end = cell.data() + cell.size();
      const auto [ptr, ec] = std::from_chars(cell.data(), end, x);
      if (ec != std::errc() || ptr != end || !std::isfinite(x)) throw bad("'" + cell + "' is not a finite number");
      v.push_back(x);
    }
    if (v.size() != 4 && v.size() != 10) throw bad("a bead needs x,y,z,radius or those and vx,vy,vz,wx,wy,wz");
    if (!(v[3] > 0.0)) throw bad("the radius must be positive");
    bed.position.push_back({v[0], v[1], v[2]});
    bed.radius.push_back(v[3]);
    bed.velocity.push_back(v.size() == 10 ? Vec3{v[4], v[5], v[6]} : Vec3{});
    bed.angular_velocity.push_back(v.size() == 10 ? Vec3{v[7], v[8], v[9]} : Vec3{});
  }
  if (bed.position.empty()) throw std::runtime_error(path + ": no beads");
  if (!box_given) {
    const double w = bed_width(bed.position.size());
    double top = 0.0;
    for (std::size_t i = 0; i < bed.position.size(); ++i) top = std::max(top, bed.position[i].z + bed.radius[i]);
    bed.box = {w, w, top + 2e-3};
  }
  return bed;
}

void write_bed(const Bed& bed, const std::string& path, bool with_velocities) {
  std::ofstream out(path + ".part");
  out.precision(17);
  out << "# box " << bed.box.x << ' ' << bed.box.y << ' ' << bed.box.z << '\n';
  out << (with_velocities ? "x,y,z,radius,vx,vy,vz,wx,wy,wz\n" : "x,y,z,radius\n");
  for (std::size_t i = 0; i < bed.position.size(); ++i) {
    const Vec3 x = bed.position[i];
    out << x.x << ',' << x.y << ',' << x.z << ',' << bed.radius[i];
    if (with_velocities) {
      const Vec3 v = i < bed.velocity.size() ? bed.velocity[i] : Vec3{};
      const Vec3 w = i < bed.angular_velocity.size() ? bed.angular_velocity[i] : Vec3{};
      out << ',' << v.x << ',' << v.y << ',' << v.z << ',' << w.x << ',' << w.y << ',' << w.z;
    }
    out << '\n';
  }
  out.close();
  if (!out || std::rename((path + ".part").c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot write the bed file " + path);
}

}  // namespace sigran::bench
