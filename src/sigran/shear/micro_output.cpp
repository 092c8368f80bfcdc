// Micro-scale outputs of a test (see micro_output.hpp). Post-processing of kept frames: nothing here
// runs inside the step loop.
#include "sigran/shear/micro_output.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "sigran/io/atomic_file.hpp"
#include "sigran/micro/fields.hpp"
#include "sigran/micro/vtk_writer.hpp"

namespace sigran {

namespace {

namespace fs = std::filesystem;

void write_text(const fs::path& path, const std::string& content) { write_atomically(path, {content}); }

std::size_t nearest_frame(const std::vector<MicroFrame>& frames, double d) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < frames.size(); ++k)
    if (std::fabs(frames[k].shear_displacement - d) < std::fabs(frames[best].shear_displacement - d)) best = k;
  return best;
}

// The frame of each state: the nearest one, and each state its own frame where there are enough (two
// states nearest to one frame: the later moves to the next frame, and back from the last if needed).
std::vector<std::size_t> state_frames(const std::vector<MicroFrame>& frames, const ShearResult& result) {
  std::vector<std::size_t> f;
  for (const CharacteristicState& st : result.states)
    f.push_back(nearest_frame(frames, st.shear_displacement_m));
  if (frames.size() < f.size()) return f;
  for (std::size_t k = 1; k < f.size(); ++k) f[k] = std::max(f[k], f[k - 1] + 1);
  f.back() = std::min(f.back(), frames.size() - 1);
  for (std::size_t k = f.size() - 1; k-- > 0;) f[k] = std::min(f[k], f[k + 1] - 1);
  return f;
}

// The three VTK files of a frame (particles_<tag>.vtp, contacts_<tag>.vtp, walls_<tag>.vtp) and their
// entries in a collection, whose time axis is the shear displacement in mm.
void write_frame_vtk(const fs::path& dir, const std::string& tag, const MicroFrame& frame, std::vector<PvdEntry>& pvd) {
  write_particles_vtp(dir / ("particles_" + tag + ".vtp"), frame);
  write_contacts_vtp(dir / ("contacts_" + tag + ".vtp"), frame);
  write_walls_vtp(dir / ("walls_" + tag + ".vtp"), frame);
  const double t_mm = 1e3 * frame.shear_displacement;
  pvd.push_back({t_mm, 0, "particles_" + tag + ".vtp", "particles"});
  pvd.push_back({t_mm, 1, "contacts_" + tag + ".vtp", "contacts"});
  pvd.push_back({t_mm, 2, "walls_" + tag + ".vtp", "walls"});
}

std::string json_number(double x) { return std::isfinite(x) ? fmt::format("{:.10g}", x) : "null"; }

std::string band_json(const BandMeasure& b) {
  return fmt::format("{{\"found\": {}, \"centre_m\": {}, \"thickness_m\": {}, \"centre_d50\": {}, \"thickness_d50\": {}}}",
                     b.found ? "true" : "false", json_number(b.centre_m), json_number(b.thickness_m),
                     json_number(b.centre_d50), json_number(b.thickness_d50));
}

std::string fabric_json(const Fabric& f) {
  return fmt::format(
      "{{\"contacts\": {}, \"eigenvalues\": [{}, {}, {}], \"anisotropy\": {}, \"principal_difference\": {}, "
      "\"major_angle_xz_deg\": {}}}",
      f.contacts, json_number(f.eigenvalues[0]), json_number(f.eigenvalues[1]), json_number(f.eigenvalues[2]),
      json_number(f.anisotropy), json_number(f.principal_difference), json_number(f.major_angle_xz_deg));
}

}  // namespace

std::string energy_budget_csv(const std::vector<ShearRow>& rows) {
  std::string out =
      "shear_displacement_m,boundary_work_J,gravity_work_J,kinetic_change_J,elastic_change_J,"
      "dissipated_sliding_J,dissipated_rolling_J,dissipated_damping_J,closure_error_J,relative_closure_error\n";
  for (const ShearRow& r : rows) {
    const EnergyReport& e = r.energy;
    fmt::format_to(std::back_inserter(out), "{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.9g},{:.6g}\n",
                   r.shear_displacement, e.books.boundary_work, e.books.gravity_work,
                   e.now.kinetic() - e.initial.kinetic(), e.now.elastic() - e.initial.elastic(), e.books.sliding,
                   e.books.rolling, e.books.damping, e.closure_error(), e.relative_closure_error());
  }
  return out;
}

std::string network_csv(const MicroFrame& f) {
  std::string out = "x_i_m,z_i_m,x_j_m,z_j_m,normal_force_N,tangential_force_N,sliding\n";
  for (const ContactRecord& c : f.contacts) {
    if (c.j < 0) continue;
    fmt::format_to(std::back_inserter(out), "{:.7g},{:.7g},{:.7g},{:.7g},{:.6g},{:.6g},{}\n", c.point_i.x,
                   c.point_i.z, c.point_j.x, c.point_j.z, c.normal_magnitude(), c.tangential_magnitude(),
                   c.sliding ? 1 : 0);
  }
  return out;
}

MicroSummary write_micro_outputs(const fs::path& dir, const ShearReport& report, const ShearResult& result,
                                 const DirectShearSpec& spec) {
  if (report.frames.empty()) throw std::invalid_argument("no micro-scale frames were kept (micro.enabled = false)");
  fs::create_directories(dir);
  MicroSummary out;
  const double d50 = report.d50;
  const double cell = spec.grid_cell_d50 * d50;
  std::vector<PvdEntry> pvd;
  std::string band_rows =
      "state,shear_displacement_m,frame_displacement_m,velocity_found,velocity_centre_m,velocity_thickness_m,"
      "velocity_centre_d50,velocity_thickness_d50,rotation_found,rotation_centre_m,rotation_thickness_m,"
      "rotation_centre_d50,rotation_thickness_d50,extent,localised_left_m,localised_right_m\n";
  std::string extent_rows = "state,";
  std::string fabric_rows =
      "state,set,contacts,f1,f2,f3,anisotropy,principal_difference,major_angle_xz_deg,mean_normal_force_N\n";
  bool extent_header = false;
  const std::vector<std::size_t> frame_of = state_frames(report.frames, result);
  for (std::size_t k = 0; k < result.states.size(); ++k) {
    MicroState& st = out.states[k];
    st.name = result.states[k].name;
    st.shear_displacement = result.states[k].shear_displacement_m;
    st.frame = frame_of[k];
    MicroFrame frame = report.frames[st.frame];
    frame.state = st.name;
    st.frame_displacement = frame.shear_displacement;
    const std::string s(1, st.name);

    write_frame_vtk(dir, s, frame, pvd);
    write_text(dir / ("network_" + s + ".csv"), network_csv(frame));
    write_text(dir / ("fields_" + s + ".csv"), plane_field_csv(plane_field(frame, frame_grid(frame, cell))));
    const Profile profile = height_profile(frame, spec.profile_bin_d50 * d50);
    write_text(dir / ("profile_" + s + ".csv"), profile_csv(profile));
    out.files += 6;

    st.band = measure_band(profile, report.velocity, d50);
    ExtentOptions extent_options;
    extent_options.bin_d50 = spec.profile_bin_d50;
    st.extent = band_extent(frame, report.velocity, d50, 0, extent_options);
    st.fabric = fabric(frame);
    const BandMeasure& bv = st.band.velocity;
    const BandMeasure& br = st.band.rotation;
    fmt::format_to(std::back_inserter(band_rows), "{},{:.9g},{:.9g},{},{:.9g},{:.9g},{:.6g},{:.6g},{},{:.9g},{:.9g},{:.6g},{:.6g},{:.6g},{:.9g},{:.9g}\n",
                   s, st.shear_displacement, st.frame_displacement, bv.found ? 1 : 0, bv.centre_m, bv.thickness_m,
                   bv.centre_d50, bv.thickness_d50, br.found ? 1 : 0, br.centre_m, br.thickness_m, br.centre_d50,
                   br.thickness_d50, st.extent.extent, st.extent.left_localised_m, st.extent.right_localised_m);
    // The column table carries its own header: prefix every row with the state.
    const std::string columns = band_extent_csv(st.extent);
    const std::size_t eol = columns.find('\n');
    if (!extent_header) {
      extent_rows += columns.substr(0, eol + 1);
      extent_header = true;
    }
    for (std::size_t a = eol + 1; a < columns.size();) {
      const std::size_t b = columns.find('\n', a);
      extent_rows += s + "," + columns.substr(a, b - a + 1);
      a = b + 1;
    }
    const std::pair<const char*, const Fabric*> sets[] = {
        {"all", &st.fabric.all}, {"strong", &st.fabric.strong}, {"weak", &st.fabric.weak}};
    for (const auto& [name, f] : sets)
      fmt::format_to(std::back_inserter(fabric_rows), "{},{},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", s,
                     name, f->contacts, f->eigenvalues[0], f->eigenvalues[1], f->eigenvalues[2], f->anisotropy,
                     f->principal_difference, f->major_angle_xz_deg, st.fabric.mean_normal_force);
  }
  write_pvd(dir / "states.pvd", pvd);
  write_text(dir / "band.csv", band_rows);
  write_text(dir / "band_extent.csv", extent_rows);
  write_text(dir / "fabric.csv", fabric_rows);
  write_text(dir / "energy_budget.csv", energy_budget_csv(report.rows));
  out.relative_closure_error = report.rows.back().energy.relative_closure_error();

  std::string js = fmt::format(
      "{{\n  \"normal_stress_pa\": {},\n  \"shear_velocity_m_s\": {},\n  \"d50_m\": {},\n  \"lower_height_m\": {},\n"
      "  \"grid_cell_m\": {},\n  \"profile_bin_m\": {},\n  \"frames_kept\": {},\n  \"frame_interval_m\": {},\n"
      "  \"relative_closure_error\": {},\n  \"states\": {{",
      json_number(report.normal_stress), json_number(report.velocity), json_number(d50),
      json_number(spec.lower_height), json_number(cell), json_number(spec.profile_bin_d50 * d50), report.frames.size(), json_number(frame_interval(spec)),
      json_number(out.relative_closure_error));
  for (std::size_t k = 0; k < out.states.size(); ++k) {
    const MicroState& st = out.states[k];
    fmt::format_to(std::back_inserter(js),
                   "{}\n    \"{}\": {{\"shear_displacement_m\": {}, \"frame_displacement_m\": {}, \"band_velocity\": {}, "
                   "\"band_rotation\": {}, \"extent\": {}, \"localised_left_m\": {}, \"localised_right_m\": {}, "
                   "\"fabric_all\": {}, \"fabric_strong\": {}, \"mean_normal_force_N\": {}}}",
                   k ? "," : "", st.name, json_number(st.shear_displacement), json_number(st.frame_displacement),
                   band_json(st.band.velocity), band_json(st.band.rotation), json_number(st.extent.extent),
                   json_number(st.extent.left_localised_m), json_number(st.extent.right_localised_m),
                   fabric_json(st.fabric.all), fabric_json(st.fabric.strong),
                   json_number(st.fabric.mean_normal_force));
  }
  js += "\n  }\n}\n";
  write_text(dir / "micro.json", js);
  out.files += 6;
  return out;
}

std::size_t write_all_frames(const fs::path& dir, const ShearReport& report) {
  fs::create_directories(dir);
  std::vector<PvdEntry> pvd;
  for (std::size_t k = 0; k < report.frames.size(); ++k) {
    write_frame_vtk(dir, fmt::format("{:04d}", k), report.frames[k], pvd);
  }
  write_pvd(dir / "frames.pvd", pvd);
  return 3 * report.frames.size() + 1;
}

}  // namespace sigran
