// Writes a small synthetic direct shear series (50, 200, 400 kPa) the way a series run lays it out, for the
// plotting script's test: one curve CSV per test and the summary written by the analysis module itself
// (summary.json, table3.md, table3.csv, envelopes.csv), so that the script is tested on the real format.
#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "sigran/analysis/direct_shear_analysis.hpp"
#include "support/synthetic_shear.hpp"

namespace fs = std::filesystem;
using namespace sigran;

namespace {

void write_file(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// Deterministic jitter in [-1, 1) (a DEM curve is never smooth; the script must not care).
double jitter(std::uint64_t& state) {
  state = state * 6364136223846793005ULL + 1442695040888963407ULL;
  return static_cast<double>(state >> 11) / static_cast<double>(1ULL << 52) - 1.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_synthetic_series OUT_DIR\n";
    return 2;
  }
  try {
    const fs::path dir = argv[1];
    fs::create_directories(dir);
    std::vector<ShearResult> results;
    std::vector<std::string> files;
    std::uint64_t rng = 12345;
    for (double sigma : {50e3, 200e3, 400e3}) {
      // The paper's trend: the peak ratio and the dilation fall with the normal stress.
      testing::SyntheticShear syn;
      syn.normal_stress_pa = sigma;
      syn.samples = 201;
      syn.spacing_m = 4e-5;  // 0-8 mm
      syn.r_peak = 0.58 + 6e3 / sigma;
      syn.s_max = std::tan((9.0 - 2.0 * sigma / 400e3) * std::numbers::pi / 180.0);
      ShearCurve c = syn.curve();
      for (std::size_t i = 0; i < c.stress_ratio.size(); ++i) {
        c.stress_ratio[i] += 0.005 * jitter(rng);
        c.vertical_displacement_m[i] += 1e-6 * jitter(rng);
      }
      results.push_back(analyse_shear(c));

      // Columns in another order than the script's and others besides, as a series run writes them.
      const std::string name = "test_" + std::to_string(static_cast<int>(sigma / 1e3)) + "kPa";
      fs::create_directories(dir / name);
      std::string csv = "time_s,shear_displacement_m,shear_force_n,vertical_displacement_m,stress_ratio\n";
      for (std::size_t i = 0; i < c.stress_ratio.size(); ++i)
        csv += fmt::format("{:.6g},{:.9g},{:.9g},{:.9g},{:.9g}\n", static_cast<double>(i) * 0.01,
                           c.shear_displacement_m[i], c.stress_ratio[i] * sigma * 55e-3 * 55e-3,
                           c.vertical_displacement_m[i], c.stress_ratio[i]);
      write_file(dir / name / "curve.csv", csv);
      files.push_back(name + "/curve.csv");
    }
    const SeriesEnvelopes env = fit_series_envelopes(results);
    write_file(dir / "summary.json", table3_json(results, env.with_cohesion, env.through_origin, files));
    write_file(dir / "table3.md", table3_markdown(results, env.with_cohesion, env.through_origin));
    write_file(dir / "table3.csv", table3_csv(results));
    write_file(dir / "envelopes.csv", envelopes_csv(env.with_cohesion, env.through_origin));
  } catch (const std::exception& e) {
    std::cerr << "make_synthetic_series: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
