// VTK XML writers of micro-scale frames (see vtk_writer.hpp). The XML header and the appended binary
// block are built in memory, one pass over each array, and written with one open and one rename.
#include "sigran/micro/vtk_writer.hpp"

#include <fmt/format.h>

#include <array>
#include <bit>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

#include "sigran/io/atomic_file.hpp"

namespace sigran {

namespace fs = std::filesystem;

namespace {

// VTK reads the raw block in the byte order the file declares, so the host's own order needs no swapping.
constexpr std::string_view kByteOrder =
    std::endian::native == std::endian::little ? "LittleEndian" : "BigEndian";

template <class T>
constexpr std::string_view vtk_type();
template <>
constexpr std::string_view vtk_type<double>() {
  return "Float64";
}
template <>
constexpr std::string_view vtk_type<std::int32_t>() {
  return "Int32";
}
template <>
constexpr std::string_view vtk_type<std::int64_t>() {
  return "Int64";
}
template <>
constexpr std::string_view vtk_type<std::uint8_t>() {
  return "UInt8";
}

std::string xml_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// One PolyData file being assembled: XML elements in `xml_`, array bytes in `blob_` in the same order.
// Each appended array is a UInt64 byte count followed by the values; `offset` is where its count starts.
class PolyDataFile {
 public:
  PolyDataFile() {
    xml_ = fmt::format(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"{}\" "
        "header_type=\"UInt64\">\n  <PolyData>\n",
        kByteOrder);
  }

  void line(std::string_view text, int indent) {
    xml_.append(static_cast<std::size_t>(2 * indent), ' ');
    xml_ += text;
    xml_ += '\n';
  }

  // TIME for readers that look for it by that name, TimeValue for VTK's own (the name its writers use).
  void field_data(const MicroFrame& frame) {
    line("<FieldData>", 2);
    const std::array<std::pair<std::string_view, double>, 3> values{
        {{"TIME", frame.time}, {"TimeValue", frame.time}, {"shear_displacement", frame.shear_displacement}}};
    for (const auto& entry : values) {
      const double value = entry.second;
      array<double>(
          entry.first, 1, 1, [value](std::size_t, auto put) { put(value); }, 3, true);
    }
    line("</FieldData>", 2);
  }

  void begin_piece(std::size_t n_points, std::size_t n_verts, std::size_t n_lines, std::size_t n_polys) {
    line(fmt::format(
             "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"{}\" NumberOfLines=\"{}\" NumberOfStrips=\"0\" "
             "NumberOfPolys=\"{}\">",
             n_points, n_verts, n_lines, n_polys),
         2);
  }

  // `fill(k, put)` calls put(value) `components` times for tuple k; the bytes go straight into the blob,
  // grown once per array, so that a frame of 10^5 particles costs no per-value allocation or stream call.
  template <class T, class Fill>
  void array(std::string_view name, int components, std::size_t tuples, Fill fill, int indent = 4,
             bool field = false) {
    const std::size_t bytes = tuples * static_cast<std::size_t>(components) * sizeof(T);
    line(fmt::format("<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"{} format=\"appended\" "
                     "offset=\"{}\"/>",
                     vtk_type<T>(), name, components,
                     field ? fmt::format(" NumberOfTuples=\"{}\"", tuples) : std::string(), blob_.size()),
         indent);
    const std::uint64_t count = bytes;
    const std::size_t start = blob_.size();
    blob_.resize(start + sizeof count + bytes);
    char* p = blob_.data() + start;
    std::memcpy(p, &count, sizeof count);
    p += sizeof count;
    const auto put = [&p](T v) {
      std::memcpy(p, &v, sizeof v);
      p += sizeof v;
    };
    for (std::size_t k = 0; k < tuples; ++k) fill(k, put);
    if (p != blob_.data() + blob_.size())
      throw std::logic_error(
          fmt::format("vtk_writer: array '{}' filled with the wrong number of values", name));
  }

  void vec3_array(std::string_view name, const std::vector<Vec3>& v) {
    array<double>(name, 3, v.size(), [&v](std::size_t k, auto put) {
      put(v[k].x);
      put(v[k].y);
      put(v[k].z);
    });
  }

  void points(std::size_t count, const auto& point) {
    line("<Points>", 3);
    array<double>("Points", 3, count, [&point](std::size_t k, auto put) {
      const Vec3 p = point(k);
      put(p.x);
      put(p.y);
      put(p.z);
    });
    line("</Points>", 3);
  }

  // Cells of `size` points each; node(k) is entry k of the flat connectivity.
  void cells(std::string_view tag, std::size_t count, int size, const auto& node) {
    line(fmt::format("<{}>", tag), 3);
    array<std::int64_t>("connectivity", 1, count * static_cast<std::size_t>(size),
                        [&node](std::size_t k, auto put) { put(node(k)); });
    array<std::int64_t>("offsets", 1, count,
                        [size](std::size_t k, auto put) { put(static_cast<std::int64_t>(k + 1) * size); });
    line(fmt::format("</{}>", tag), 3);
  }

  void write(const fs::path& path) {
    line("</Piece>", 2);
    xml_ += "  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";
    write_atomically(path, {xml_, blob_, "\n  </AppendedData>\n</VTKFile>\n"});
  }

 private:
  std::string xml_;
  std::string blob_;
};

std::int64_t as_index(std::size_t k) { return static_cast<std::int64_t>(k); }

}  // namespace

void write_particles_vtp(const fs::path& path, const MicroFrame& frame) {
  const std::size_t n = frame.size();
  const auto check = [&](std::size_t size, std::string_view what) {
    if (size != n)
      throw std::invalid_argument(fmt::format("write_particles_vtp '{}': the frame has {} radii but {} {}",
                                              path.string(), n, size, what));
  };
  check(frame.position.size(), "positions");
  check(frame.velocity.size(), "velocities");
  check(frame.angular_velocity.size(), "angular velocities");
  check(frame.rotation.size(), "rotations");
  check(frame.coordination.size(), "coordination numbers");
  check(frame.dissipated_sliding.size(), "sliding dissipations");
  check(frame.dissipated_rolling.size(), "rolling dissipations");
  check(frame.sliding_rate.size(), "sliding rates");
  check(frame.rotational_energy.size(), "rotational energies");

  PolyDataFile f;
  f.field_data(frame);
  f.begin_piece(n, n, 0, 0);
  // radius as the active scalars: ParaView's Glyph and Point Gaussian scale by it without further setup.
  f.line("<PointData Scalars=\"radius\" Vectors=\"velocity\">", 3);
  const auto scalar = [&f, n](std::string_view name, const std::vector<double>& v) {
    f.array<double>(name, 1, n, [&v](std::size_t k, auto put) { put(v[k]); });
  };
  scalar("radius", frame.radius);
  f.vec3_array("velocity", frame.velocity);
  f.vec3_array("angular_velocity", frame.angular_velocity);
  f.vec3_array("rotation", frame.rotation);
  f.array<double>("rotation_angle", 1, n, [&](std::size_t k, auto put) { put(norm(frame.rotation[k])); });
  f.array<std::int32_t>("coordination", 1, n, [&](std::size_t k, auto put) { put(frame.coordination[k]); });
  scalar("dissipated_sliding", frame.dissipated_sliding);
  scalar("dissipated_rolling", frame.dissipated_rolling);
  scalar("sliding_rate", frame.sliding_rate);
  scalar("rotational_energy", frame.rotational_energy);
  f.array<double>("speed", 1, n, [&](std::size_t k, auto put) { put(norm(frame.velocity[k])); });
  f.line("</PointData>", 3);
  f.points(n, [&](std::size_t k) { return frame.position[k]; });
  f.cells("Verts", n, 1, [](std::size_t k) { return as_index(k); });
  f.write(path);
}

void write_contacts_vtp(const fs::path& path, const MicroFrame& frame) {
  const std::vector<ContactRecord>& c = frame.contacts;
  const std::size_t m = c.size();
  PolyDataFile f;
  f.field_data(frame);
  f.begin_piece(2 * m, 0, m, 0);
  f.line("<CellData Scalars=\"force_magnitude\" Vectors=\"normal_force\">", 3);
  const auto vec = [&](std::string_view name, Vec3 ContactRecord::*member) {
    f.array<double>(name, 3, m, [&](std::size_t k, auto put) {
      const Vec3& v = c[k].*member;
      put(v.x);
      put(v.y);
      put(v.z);
    });
  };
  vec("normal_force", &ContactRecord::normal_force);
  vec("tangential_force", &ContactRecord::tangential_force);
  f.array<double>("normal_force_magnitude", 1, m,
                  [&](std::size_t k, auto put) { put(c[k].normal_magnitude()); });
  f.array<double>("tangential_force_magnitude", 1, m,
                  [&](std::size_t k, auto put) { put(c[k].tangential_magnitude()); });
  f.array<double>("force_magnitude", 1, m,
                  [&](std::size_t k, auto put) { put(norm(c[k].normal_force + c[k].tangential_force)); });
  f.array<std::uint8_t>("sliding", 1, m, [&](std::size_t k, auto put) { put(std::uint8_t{c[k].sliding}); });
  f.array<std::int32_t>("particle_i", 1, m, [&](std::size_t k, auto put) { put(c[k].i); });
  f.array<std::int32_t>("particle_j", 1, m, [&](std::size_t k, auto put) { put(c[k].j); });
  f.line("</CellData>", 3);
  f.points(2 * m, [&](std::size_t k) { return k % 2 == 0 ? c[k / 2].point_i : c[k / 2].point_j; });
  f.cells("Lines", m, 2, [](std::size_t k) { return as_index(k); });
  f.write(path);
}

void write_walls_vtp(const fs::path& path, const MicroFrame& frame) {
  const std::vector<WallRecord>& w = frame.walls;
  const std::size_t nw = w.size();
  // Corner a + 2b + 4c: a, b the + side along u, v; c on the back (at -thickness n). Each quad runs
  // counter-clockwise seen from outside when (u, v, n) is right-handed.
  static constexpr std::array<std::array<int, 4>, 6> kQuads{{
      {0, 1, 3, 2},  // face (+n)
      {4, 6, 7, 5},  // back (-n)
      {5, 7, 3, 1},  // +u
      {0, 2, 6, 4},  // -u
      {6, 2, 3, 7},  // +v
      {5, 1, 0, 4},  // -v
  }};
  std::vector<bool> flip(nw);  // a left-handed frame turns every quad inside out: reverse them
  for (std::size_t k = 0; k < nw; ++k) flip[k] = dot(cross(w[k].u, w[k].v), w[k].n) < 0.0;

  PolyDataFile f;
  f.field_data(frame);
  f.begin_piece(8 * nw, 0, 0, 6 * nw);
  f.line("<CellData Scalars=\"wall\">", 3);
  f.array<std::int32_t>("wall", 1, 6 * nw,
                        [](std::size_t k, auto put) { put(static_cast<std::int32_t>(k / 6)); });
  f.line("</CellData>", 3);
  f.points(8 * nw, [&](std::size_t k) {
    const WallRecord& r = w[k / 8];
    const std::size_t corner = k % 8;
    const double su = (corner & 1) ? r.half_u : -r.half_u;
    const double sv = (corner & 2) ? r.half_v : -r.half_v;
    const double sn = (corner & 4) ? -r.thickness : 0.0;
    return r.center + su * r.u + sv * r.v + sn * r.n;
  });
  f.cells("Polys", 6 * nw, 4, [&](std::size_t k) {
    const std::size_t quad = k / 4, wall = quad / 6;
    const std::size_t node = flip[wall] ? 3 - k % 4 : k % 4;
    return as_index(8 * wall) + kQuads[quad % 6][node];
  });
  f.write(path);
}

void write_pvd(const fs::path& path, const std::vector<PvdEntry>& entries) {
  std::string xml = fmt::format(
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"{}\" "
      "header_type=\"UInt64\">\n  <Collection>\n",
      kByteOrder);
  // "{}" prints the shortest decimal that reads back to the same double: frame times stay exact.
  for (const PvdEntry& e : entries)
    xml += fmt::format("    <DataSet timestep=\"{}\" part=\"{}\" file=\"{}\" name=\"{}\"/>\n", e.timestep,
                       e.part, xml_escape(e.file), xml_escape(e.name));
  xml += "  </Collection>\n</VTKFile>\n";
  write_atomically(path, {xml});
}

}  // namespace sigran
