// The oedometer test (oedometer.hpp): one load step per stage, each a servo consolidation to its stress.
#include "sigran/lab/oedometer.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <ostream>
#include <sstream>

#include "sigran/io/atomic_file.hpp"
#include "sigran/io/csv_reader.hpp"
#include "sigran/io/progress.hpp"
#include "sigran/lab/lab_test_run.hpp"
#include "sigran/stage/stage_driver.hpp"

namespace sigran {

namespace {

namespace fs = std::filesystem;

// "SIGRANO1": an oedometer test's checkpoint (stage_driver.hpp).
constexpr std::uint64_t kOedometerTag = 0x53494752414e4f31ull;

// One load step: the platen's servo retargeted to `target` (Pa) and the stress held like a
// consolidation; then the step's row.
class LoadStep final : public Stage {
 public:
  LoadStep(const DirectShearSpec& spec, double target, double previous, std::size_t platen, double area,
           double solids)
      : spec_(spec), target_(target), previous_(previous), platen_(platen), area_(area), solids_(solids) {}

  std::string name() const override {
    return fmt::format("{} {:g} kPa", previous_ > target_ ? "unload to" : "load to", target_ / 1e3);
  }

  bool run(Simulation& sim, std::uint64_t max_steps) override {
    if (!started_) {
      // The servo of the direct shear's consolidation, with its stiffness estimate at this stress; a new
      // one per step, so that it measures the bed afresh from where the last step left it.
      const double height = sim.walls[platen_].center.z;
      sim.walls[platen_].controller =
          platen_servo(sim, spec_, target_, height, shear_velocity(spec_, std::max(target_, previous_)));
      started_ = true;
      start_time_ = sim.time();
      start_step_ = sim.step_count();
    }
    const std::uint64_t steps = std::min(max_steps, kConsolidationWindowSteps - in_window_);
    in_window_ += sim.run_while(steps, [&](const Simulation::StepView& v) {
      const double stress = v.walls[platen_].force_from_particles.z / area_;
      sum_ += stress;
      lowest_ = std::min(lowest_, stress);
      highest_ = std::max(highest_, stress);
      return true;
    });
    if (in_window_ < kConsolidationWindowSteps) return false;
    const double mean = sum_ / static_cast<double>(kConsolidationWindowSteps);
    windows_.push_back({sim.step_count(), sim.time() - start_time_, mean, lowest_, highest_,
                        sim.walls[platen_].center.z, 1u});
    last_mean_ = mean;
    in_window_ = 0;
    sum_ = 0.0;
    lowest_ = std::numeric_limits<double>::infinity();
    highest_ = -lowest_;
    good_windows_ = std::fabs(mean / target_ - 1.0) < spec_.stress_tolerance ? good_windows_ + 1 : 0;
    if (good_windows_ >= 2) {
      const double h = sim.walls[platen_].center.z;
      row_.target_stress = target_;
      row_.stress = mean;
      row_.height = h;
      row_.solid_fraction = solids_ / (area_ * h);
      row_.void_ratio = 1.0 / row_.solid_fraction - 1.0;
      row_.steps = sim.step_count() - start_step_;
      row_.time = sim.time() - start_time_;
      done_ = true;
      return true;
    }
    if (sim.time() - start_time_ > kConsolidationMaxTime)
      throw std::runtime_error(fmt::format(
          "oedometer: the step to {:g} kPa did not hold within {:g} % in {:g} s (mean {:.4g} kPa over the last "
          "window; the platen's history is in oedometer_windows.csv): check the servo settings",
          target_ / 1e3, spec_.stress_tolerance * 100, kConsolidationMaxTime, mean / 1e3));
    return false;
  }

  double fraction() const override {
    // Nine tenths for the way from the last stress to this one, the last tenth for the two windows held.
    const double way = last_mean_ > 0.0 ? std::clamp((last_mean_ - previous_) / (target_ - previous_), 0.0, 1.0) : 0.0;
    return std::min(0.99, 0.9 * way + 0.05 * good_windows_);
  }
  std::string detail() const override {
    return last_mean_ > 0.0 ? fmt::format("platen {:.4g} kPa, {} of 2 windows held", last_mean_ / 1e3, good_windows_)
                            : std::string();
  }

  void save(BinaryWriter& out) const override {
    out.put<std::uint8_t>(started_ ? 1 : 0);
    out.put<std::uint8_t>(done_ ? 1 : 0);
    out.put<std::uint64_t>(in_window_);
    out.put<std::uint64_t>(start_step_);
    out.put<std::int32_t>(good_windows_);
    for (double x : {start_time_, sum_, lowest_, highest_, last_mean_}) out.put(x);
    out.put(windows_);
    out.put(row_);
  }
  void load(BinaryReader& in) override {
    started_ = in.get<std::uint8_t>() != 0;
    done_ = in.get<std::uint8_t>() != 0;
    in_window_ = in.get<std::uint64_t>();
    start_step_ = in.get<std::uint64_t>();
    good_windows_ = in.get<std::int32_t>();
    for (double* x : {&start_time_, &sum_, &lowest_, &highest_, &last_mean_}) in.get(*x);
    in.get(windows_);
    in.get(row_);
    if (in_window_ >= kConsolidationWindowSteps || good_windows_ < 0 || good_windows_ > 2)
      in.fail("inconsistent oedometer step");
  }

  const OedometerRow& row() const { return row_; }
  const std::vector<ConsolidationWindow>& windows() const { return windows_; }
  double target() const { return target_; }

 private:
  const DirectShearSpec& spec_;
  double target_, previous_;
  std::size_t platen_;
  double area_, solids_;
  bool started_ = false, done_ = false;
  std::uint64_t in_window_ = 0, start_step_ = 0;
  int good_windows_ = 0;
  double start_time_ = 0.0, sum_ = 0.0, lowest_ = std::numeric_limits<double>::infinity(), highest_ = -lowest_;
  double last_mean_ = 0.0;
  std::vector<ConsolidationWindow> windows_;
  OedometerRow row_;
};

// Least-squares slope of y on x; NaN with fewer than two points or no spread in x.
double slope(const std::vector<double>& x, const std::vector<double>& y) {
  const std::size_t n = x.size();
  if (n < 2) return std::numeric_limits<double>::quiet_NaN();
  double mx = 0.0, my = 0.0;
  for (std::size_t k = 0; k < n; ++k) mx += x[k], my += y[k];
  mx /= static_cast<double>(n), my /= static_cast<double>(n);
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t k = 0; k < n; ++k) sxx += (x[k] - mx) * (x[k] - mx), sxy += (x[k] - mx) * (y[k] - my);
  return sxx > 0.0 ? sxy / sxx : std::numeric_limits<double>::quiet_NaN();
}

std::string number(double x) { return std::isfinite(x) ? fmt::format("{:.10g}", x) : "null"; }

std::string oedometer_json(const OedometerResult& r, const SampleReport& sample, double wall_seconds) {
  std::string s = "{\n";
  s += fmt::format("  \"steps\": {},\n", r.rows.size());
  s += fmt::format("  \"compression_index\": {},\n  \"swelling_index\": {},\n", number(r.compression_index),
                   number(r.swelling_index));
  s += "  \"constrained_modulus_pa\": [";
  for (std::size_t k = 0; k < r.constrained_modulus.size(); ++k)
    s += (k ? ", " : "") + number(r.constrained_modulus[k]);
  s += "],\n  \"void_ratio\": [";
  for (std::size_t k = 0; k < r.rows.size(); ++k) s += (k ? ", " : "") + number(r.rows[k].void_ratio);
  s += "],\n  \"stress_pa\": [";
  for (std::size_t k = 0; k < r.rows.size(); ++k) s += (k ? ", " : "") + number(r.rows[k].stress);
  s += fmt::format("],\n  \"sample_particles\": {},\n  \"sample_solid_fraction\": {},\n", sample.count,
                   number(sample.solid_fraction));
  s += fmt::format("  \"wall_seconds\": {}\n}}\n", number(wall_seconds));
  return s;
}

std::string windows_csv(const Stages& stages) {
  std::string s = "target_stress_Pa,step,time_s,mean_stress_Pa,min_stress_Pa,max_stress_Pa,platen_z_m\n";
  for (const auto& stage : stages) {
    const auto& step = static_cast<const LoadStep&>(*stage);
    for (const ConsolidationWindow& w : step.windows())
      s += fmt::format("{:.10g},{},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g}\n", step.target(), w.step, w.time,
                       w.mean_stress, w.min_stress, w.max_stress, w.platen_z);
  }
  return s;
}

}  // namespace

OedometerResult analyse_oedometer(std::vector<OedometerRow> rows) {
  OedometerResult r;
  r.compression_index = r.swelling_index = std::numeric_limits<double>::quiet_NaN();
  if (rows.empty()) return r;
  const double h0 = rows.front().height;
  for (OedometerRow& row : rows) row.strain = (h0 - row.height) / h0;
  const std::size_t peak = static_cast<std::size_t>(
      std::max_element(rows.begin(), rows.end(),
                       [](const OedometerRow& a, const OedometerRow& b) { return a.target_stress < b.target_stress; }) -
      rows.begin());
  std::vector<double> x, y;
  for (std::size_t k = 0; k <= peak; ++k) x.push_back(std::log10(rows[k].stress)), y.push_back(rows[k].void_ratio);
  r.compression_index = -slope(x, y);
  x.clear(), y.clear();
  for (std::size_t k = peak; k < rows.size(); ++k)
    x.push_back(std::log10(rows[k].stress)), y.push_back(rows[k].void_ratio);
  r.swelling_index = -slope(x, y);
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const double de = rows[k].strain - rows[k - 1].strain;
    r.constrained_modulus.push_back(de != 0.0 ? (rows[k].stress - rows[k - 1].stress) / de
                                              : std::numeric_limits<double>::quiet_NaN());
  }
  r.rows = std::move(rows);
  return r;
}

std::string oedometer_csv(const std::vector<OedometerRow>& rows) {
  std::string s =
      "target_stress_Pa,stress_Pa,height_m,solid_fraction,void_ratio,strain,steps,time_s\n";
  for (const OedometerRow& r : rows)
    s += fmt::format("{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{},{:.10g}\n", r.target_stress, r.stress,
                     r.height, r.solid_fraction, r.void_ratio, r.strain, r.steps, r.time);
  return s;
}

std::vector<OedometerRow> read_oedometer_csv(const std::filesystem::path& path) {
  std::vector<OedometerRow> rows;
  for (const std::vector<double>& v : read_numeric_csv(path, "target_stress_Pa,stress_Pa,", 8)) {
    OedometerRow r;
    r.target_stress = v[0], r.stress = v[1], r.height = v[2], r.solid_fraction = v[3], r.void_ratio = v[4];
    r.strain = v[5], r.steps = static_cast<std::uint64_t>(v[6]), r.time = v[7];
    rows.push_back(r);
  }
  return rows;
}

OedometerResult run_oedometer(const OedometerRequest& req, std::ostream& log) {
  const SeriesRequest& run = req.run;
  const DirectShearSpec& spec = run.spec;
  if (req.stresses.size() < 2) throw std::invalid_argument("an oedometer path needs at least two stresses");
  LabTestRun test(run, "oedometer", kOedometerTag, log);
  if (test.complete_before()) return {};
  SampleReport sample_report;
  const Simulation sample = test.sample(sample_report);

  // The test: the sample in its box (every wall fixed: a rigid ring), the test's friction, the platen.
  Simulation sim = sample;
  sim.sort_spatially();
  set_contacts(sim, spec, spec.sliding_friction);
  const std::size_t platen = add_platen(sim, spec, req.stresses.front(), shear_velocity(spec, req.stresses.front()));
  sim.time_step_fraction = spec.time_step_fraction;
  sim.damping_integration = spec.damping_integration;
  sim.initialise();
  const double area = plan(spec).area, solids = solids_volume(sim.particles);
  Stages stages;
  for (std::size_t k = 0; k < req.stresses.size(); ++k)
    stages.push_back(std::make_unique<LoadStep>(spec, req.stresses[k], k > 0 ? req.stresses[k - 1] : 0.0, platen,
                                                area, solids));
  test.run(sim, stages,
           [&] { write_atomically(run.directory / "oedometer_windows.csv", {windows_csv(stages)}); });
  std::vector<OedometerRow> rows;
  for (const auto& stage : stages) rows.push_back(static_cast<const LoadStep&>(*stage).row());
  OedometerResult r = analyse_oedometer(std::move(rows));
  const double wall = test.wall_seconds();
  write_atomically(run.directory / "oedometer.csv", {oedometer_csv(r.rows)});
  write_atomically(run.directory / "oedometer_windows.csv", {windows_csv(stages)});
  write_atomically(run.directory / "oedometer.json", {oedometer_json(r, sample_report, wall)});
  test.finish();
  for (std::size_t k = 0; k < r.rows.size(); ++k)
    log << fmt::format("  {:>8.4g} kPa: void ratio {:.4f}, solid fraction {:.4f}, strain {:.5f}{}\n",
                       r.rows[k].stress / 1e3, r.rows[k].void_ratio, r.rows[k].solid_fraction, r.rows[k].strain,
                       k > 0 ? fmt::format(", constrained modulus {:.4g} MPa", r.constrained_modulus[k - 1] / 1e6)
                             : "");
  log << fmt::format("compression index {:.4g}, swelling index {:.4g}\n", r.compression_index, r.swelling_index);
  test.draw("plot_oedometer.py", "oedometer.png");
  log << "oedometer done in " << format_duration(wall) << "; results in " << run.directory.string() << '\n';
  return r;
}

}  // namespace sigran
