// Energy books of a small sheared sample (about 500 beads of 1-4 mm in a 20 mm periodic slice, a direct
// shear test of 1 mm) close against the work put in by the box and the platen, over the grid of damping
// ratio, rolling lever arm, time step and normal stress that a user of the direct shear test may set.
// Each dissipation book must be non-negative (a negative damping book is the signature of an unstable
// integration) and the closure within 1 % of the boundary work.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sigran/shear/direct_shear.hpp"
#include "support/tiny_shear_box.hpp"

using namespace sigran;

namespace {

struct ClosureCase {
  double damping_ratio, rolling_friction, time_step_fraction, normal_stress;
  Simulation::DampingIntegration scheme = Simulation::DampingIntegration::Implicit;
};

DirectShearSpec tiny_box(const ClosureCase& c) {
  DirectShearSpec s = test::tiny_shear_box(1e-3, 5e-5);
  s.micro = false;
  s.damping_ratio = c.damping_ratio;
  s.rolling_friction = c.rolling_friction;
  s.time_step_fraction = c.time_step_fraction;
  s.damping_integration = c.scheme;
  return s;
}

void expect_books_close(const ClosureCase& c) {
  const DirectShearSpec spec = tiny_box(c);
  SampleReport sample;
  const ShearReport r = run_direct_shear(prepare_sample(spec, sample), spec, c.normal_stress);
  const EnergyReport& e = r.rows.back().energy;
  std::printf("  beta %.2f, mu_r %.1e m, dt %.2f dt_R, %.0f kPa: %zu beads, W_b %.4e J, sliding %.4e, rolling %.4e, "
              "damping %.4e, closure %+.2e of the work\n",
              c.damping_ratio, c.rolling_friction, c.time_step_fraction, c.normal_stress / 1e3, sample.count,
              e.books.boundary_work, e.books.sliding, e.books.rolling, e.books.damping, e.relative_closure_error());
  EXPECT_EQ(r.lost, 0u);
  EXPECT_GT(e.books.boundary_work, 0.0);
  EXPECT_GE(e.books.sliding, 0.0);
  EXPECT_GE(e.books.rolling, 0.0);
  EXPECT_GE(e.books.damping, 0.0);
  EXPECT_LT(std::fabs(e.relative_closure_error()), 0.01);
}

}  // namespace

// The case that found the rolling book's error: the rolling torque, capped at I* |w_r| / dt, often stops
// the relative spin within a step in a sheared packing. Booked as |M| |w_r| dt, the books closed to -15 %
// here (rolling book 7.7e-3 J against 2.4e-3 J of work really done by the torque); trapezoidally, 1.5e-5.
TEST(EnergyClosure, ShearedSampleWithCappedRolling) {
  expect_books_close({0.24, 1e-5, 0.18, 400e3, Simulation::DampingIntegration::Explicit});
}

// The grid of issue 19 with the implicit damping integration: damping ratio 0.24 and 1 (the paper's),
// rolling lever arm 0 to 1e-5 m, 0.05 to 0.2 of the Rayleigh step, 50 and 400 kPa. With the explicit
// dashpot, beta = 1 is unstable from 0.1 here (damping books of -0.018 J at 0.1 and -1.9 J at 0.2
// against 0.07 J of work).
class EnergyClosureGrid : public testing::TestWithParam<ClosureCase> {};
TEST_P(EnergyClosureGrid, BooksClose) { expect_books_close(GetParam()); }

std::vector<ClosureCase> closure_grid() {
  std::vector<ClosureCase> cases;
  for (double beta : {0.24, 1.0})
    for (double mu_r : {0.0, 2.5e-6, 5e-6, 1e-5})
      for (double f : {0.05, 0.1, 0.2})
        for (double sigma : {50e3, 400e3}) cases.push_back({beta, mu_r, f, sigma});
  return cases;
}
std::string case_name(const testing::TestParamInfo<ClosureCase>& info) {
  const ClosureCase& c = info.param;
  auto digits = [](double x) { return std::to_string(static_cast<long long>(std::llround(x))); };
  return "beta" + digits(c.damping_ratio * 100) + "_mur" + digits(c.rolling_friction * 1e7) + "e7_dt" +
         digits(c.time_step_fraction * 100) + "_" + digits(c.normal_stress / 1e3) + "kPa";
}
INSTANTIATE_TEST_SUITE_P(Implicit, EnergyClosureGrid, testing::ValuesIn(closure_grid()), case_name);
