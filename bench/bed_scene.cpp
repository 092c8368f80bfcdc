// Preparation of the dense_bed scene: random placement in a tall cloud, pour at E = 1e6 Pa until at rest,
// stiffness raised to 6.89e10 Pa in stages of at most x1.3 with 600 steps each, relaxation at real values.
#include "bed_scene.hpp"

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

Simulation empty_box(std::size_t count, double youngs, double height) {
  Simulation sim;
  sim.pairs = PairTable({Material{"glass", youngs, youngs == kGlassE ? kGlassG : 0.0, 0.21, 2450.0},
                         Material{"steel", 2.0e11, 0.0, 0.3, 7850.0}});
  PairInput beads;
  beads.sliding_friction = 0.2;
  beads.rolling_friction = 5e-6;
  beads.damping_ratio = 1.0;
  PairInput wall = beads;
  wall.sliding_friction = 0.3;
  sim.set_pair(0, 0, beads);
  sim.set_pair(0, 1, wall);
  const double w = bed_width(count);
  sim.walls = box_walls({0, 0, 0}, {w, w, height}, 1, 2e-3, true);
  sim.domain.lo = {-3e-3, -3e-3, -3e-3};
  sim.domain.hi = {w + 3e-3, w + 3e-3, height + 3e-3};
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

Simulation dense_bed(const BedSpec& spec, const std::string& cache) {
  const double w = bed_width(spec.count);
  const double cloud_height = static_cast<double>(spec.count) * mean_volume() / (0.15 * w * w);
  std::ifstream in(cache);
  if (!in) {
    char msg[256];
    std::snprintf(msg, sizeof msg, "preparing %zu beads in a %.1f mm box (cached in %s); minutes", spec.count, w * 1e3,
                  cache.c_str());
    log(msg);
    Simulation pour = empty_box(spec.count, spec.pour_youngs, cloud_height + 4e-3);
    PlacementRequest req;
    req.lo = {1e-6, 1e-6, 1e-6};
    req.hi = {w - 1e-6, w - 1e-6, cloud_height + 3e-3};
    req.count = spec.count;
    req.seed = spec.seed;
    const SizeDistribution psd = SizeDistribution::seed_glass_beads();
    req.radius_min = 0.5 * psd.min_diameter();  // bounds for the placement grid
    req.radius_max = 0.5 * psd.max_diameter();
    const Placement pl = place_spheres(req, [&](std::mt19937_64& rng) { return 0.5 * psd.sample_diameter(rng); });
    if (!pl.complete) throw std::runtime_error("dense_bed: the cloud region is too small for the beads");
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
    pour.run(5000);
    const EnergyReport e = pour.energy_report();
    std::fprintf(stderr, "dense_bed: prepared, E_kin / released = %.2e, %zu contacts\n",
                 e.now.kinetic() / e.books.gravity_work, pour.contact_count());
    std::ofstream out(cache + ".part");
    out.precision(17);
    out << "x,y,z,radius\n";
    for (std::size_t i = 0; i < pour.particles.size(); ++i) {
      const Vec3 x = pour.particles.position[i];
      out << x.x << ',' << x.y << ',' << x.z << ',' << pour.particles.radius[i] << '\n';
    }
    out.close();
    if (!out || std::rename((cache + ".part").c_str(), cache.c_str()) != 0)
      throw std::runtime_error("dense_bed: cannot write " + cache);
    in.open(cache);
  }
  double top = 0.0;
  std::string line;
  std::getline(in, line);  // header
  std::vector<Vec3> position;
  std::vector<double> radius;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    Vec3 x;
    double r;
    char comma;
    if (!(row >> x.x >> comma >> x.y >> comma >> x.z >> comma >> r)) throw std::runtime_error("dense_bed: bad row in " + cache);
    position.push_back(x);
    radius.push_back(r);
    top = std::max(top, x.z + r);
  }
  Simulation sim = empty_box(position.size(), kGlassE, top + 2e-3);
  for (std::size_t i = 0; i < position.size(); ++i) sim.particles.add(position[i], {}, {}, radius[i], 2450.0, 0);
  return sim;
}

}  // namespace sigran::bench
