// Scenario files (scene/scenario.hpp) and run directories (scene/run_output.hpp): a valid scenario builds the
// expected simulation; each kind of bad input is refused with one line naming file, line and key;
// overrides apply or are refused; a run directory never overwrites earlier results.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sigran/contact/linear_spring_dashpot.hpp"
#include "sigran/scene/run_output.hpp"
#include "sigran/scene/scenario.hpp"

using namespace sigran;

namespace {

// A small but complete scenario: two materials, a wall, two explicit particles, a generated cloud.
const std::string kBase = R"([simulation]
duration = 1e-3
gravity = [0.0, 0.0, -9.81]

[domain]
min = [0.0, 0.0, 0.0]
max = [0.01, 0.01, 0.01]

[[materials]]
name = "glass"
youngs_modulus = 5e6
poisson_ratio = 0.21
density = 2450.0

[[materials]]
name = "steel"
youngs_modulus = 2e11
poisson_ratio = 0.3
density = 7850.0

[[interactions]]
materials = ["glass", "glass"]
sliding_friction = 0.2
rolling_friction = 5e-6
damping_ratio = 1.0

[[interactions]]
materials = ["glass", "steel"]
sliding_friction = 0.3
damping_ratio = 1.0

[[particles]]
name = "a"
material = "glass"
position = [0.002, 0.005, 0.002]
radius = 5e-4

[[particles]]
name = "b"
material = "glass"
position = [0.004, 0.005, 0.002]
velocity = [0.0, 0.0, -0.1]
radius = 5e-4

[[generate]]
material = "glass"
region_min = [0.0, 0.0, 0.004]
region_max = [0.01, 0.01, 0.01]
count = 40
radius_min = 3e-4
radius_max = 5e-4
seed = 7

[[walls]]
name = "floor"
material = "steel"
center = [0.005, 0.005, 0.0]
u = [1.0, 0.0, 0.0]
v = [0.0, 1.0, 0.0]
half_extent = [0.005, 0.005]
thickness = 1e-3

[output]
interval = 1e-4
track = ["a", "b"]
)";

std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test text has no '" + from + "'");
  return text.substr(0, at) + to + text.substr(at + from.size());
}

// 1-based line of the first line holding `marker`.
int line_of(const std::string& text, const std::string& marker) {
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (line.find(marker) != std::string::npos) return n;
  return -1;
}

std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("sigran_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

}  // namespace

TEST(Scenario, ValidScenarioBuildsTheSimulation) {
  Scenario sc = parse_scenario(kBase, "cases/base.toml");
  const Simulation& sim = sc.simulation;
  EXPECT_EQ(sc.name, "base");
  EXPECT_DOUBLE_EQ(sc.duration, 1e-3);
  EXPECT_EQ(sim.particles.size(), 42u);
  ASSERT_EQ(sim.pairs.count(), 2);
  EXPECT_EQ(sim.pairs.material(0).name, "glass");
  EXPECT_EQ(sim.pairs.material(1).name, "steel");
  EXPECT_NEAR(sim.pairs.material(0).shear_modulus, 5e6 / (2 * 1.21), 1e-6);  // derived
  EXPECT_DOUBLE_EQ(sim.pairs(0, 1).sliding_friction, 0.3);
  EXPECT_DOUBLE_EQ(sim.pairs(0, 0).rolling_friction, 5e-6);
  ASSERT_EQ(sim.walls.size(), 1u);
  EXPECT_EQ(sim.walls[0].name, "floor");
  EXPECT_EQ(sim.walls[0].motion, WallMotion::Fixed);
  EXPECT_DOUBLE_EQ(sim.walls[0].n.z, 1.0);
  EXPECT_DOUBLE_EQ(sim.gravity.z, -9.81);
  EXPECT_NEAR(sim.time_step, 0.2 * sim.critical_time_step(), 1e-18);
  EXPECT_DOUBLE_EQ(sim.particles.velocity[1].z, -0.1);
  for (std::size_t i = 2; i < sim.particles.size(); ++i) {
    EXPECT_GE(sim.particles.radius[i], 3e-4);
    EXPECT_LE(sim.particles.radius[i], 5e-4);
    EXPECT_GE(sim.particles.position[i].z - sim.particles.radius[i], 0.004 - 1e-12);
  }
  EXPECT_EQ(sc.output.directory, "runs/base");
  EXPECT_EQ(sc.output.track_index, (std::vector<std::size_t>{0, 1}));
  EXPECT_DOUBLE_EQ(sc.output.trajectory_interval, 1e-4);
}

TEST(Scenario, ServoAndVelocityWallsAndRestitution) {
  std::string text = replaced(kBase, "thickness = 1e-3\n",
                              "thickness = 1e-3\nmotion = \"velocity\"\nvelocity = [0.0, 0.0, 0.01]\n");
  text += R"(
[[walls]]
name = "platen"
material = "steel"
center = [0.005, 0.005, 0.0101]
u = [0.0, 2.0, 0.0]
v = [1.0, 0.0, 0.0]
half_extent = [0.005, 0.005]
thickness = 1e-3
motion = "servo"
target_force = 1.0
gain = 0.01
max_speed = 0.02
)";
  text = replaced(text, "sliding_friction = 0.3\ndamping_ratio = 1.0", "sliding_friction = 0.3\nrestitution = 0.5\nrestitution_model = \"liggghts\"");
  const Scenario sc = parse_scenario(text, "servo.toml");
  ASSERT_EQ(sc.simulation.walls.size(), 2u);
  EXPECT_EQ(sc.simulation.walls[0].motion, WallMotion::Velocity);
  EXPECT_DOUBLE_EQ(sc.simulation.walls[0].velocity.z, 0.01);
  const Wall& platen = sc.simulation.walls[1];
  EXPECT_EQ(platen.motion, WallMotion::Controlled);
  EXPECT_DOUBLE_EQ(platen.u.y, 1.0);  // normalised
  EXPECT_DOUBLE_EQ(platen.n.z, -1.0);
  ASSERT_NE(dynamic_cast<const ForceServo*>(platen.controller.get()), nullptr);
  EXPECT_DOUBLE_EQ(dynamic_cast<const ForceServo*>(platen.controller.get())->target_force(), 1.0);
  const PairParams& gs = sc.simulation.pairs(0, 1);
  EXPECT_GT(gs.damping_ratio_normal, gs.damping_ratio_tangential);  // the LIGGGHTS mapping's two prefactors
}

struct BadCase {
  const char* what;
  std::string from, to;  // edit of kBase; `to` marks the line the error must name with "#<-"
  std::string key;
};

class BadInput : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadInput, IsRefusedWithFileLineAndKey) {
  const BadCase& c = GetParam();
  const std::string text = c.from.empty() ? c.to + kBase : replaced(kBase, c.from, c.to);
  const int line = line_of(text, "#<-");
  ASSERT_GT(line, 0) << "case has no marker";
  try {
    parse_scenario(text, "cases/bad.toml");
    FAIL() << c.what << ": accepted";
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    const std::string where = "cases/bad.toml:" + std::to_string(line) + ": key '" + c.key + "': ";
    EXPECT_EQ(msg.rfind(where, 0), 0u) << c.what << "\n  expected prefix: " << where << "\n  got: " << msg;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Scenario, BadInput,
    ::testing::Values(
        BadCase{"unknown root key", "", "colour = 1 #<-\n", "colour"},
        BadCase{"unknown section key", "duration = 1e-3", "duration = 1e-3\nduraton = 2 #<-",
                "simulation.duraton"},
        BadCase{"unknown key in an array entry", "poisson_ratio = 0.21", "poisson = 0.21 #<-",
                "materials.0.poisson"},
        BadCase{"wrong type", "duration = 1e-3", "duration = \"fast\" #<-", "simulation.duration"},
        BadCase{"vector of two", "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81] #<-",
                "simulation.gravity"},
        BadCase{"negative radius", "velocity = [0.0, 0.0, -0.1]\nradius = 5e-4",
                "velocity = [0.0, 0.0, -0.1]\nradius = -5e-4 #<-", "particles.1.radius"},
        BadCase{"missing radius",
                "[[particles]]\nname = \"a\"\nmaterial = \"glass\"\nposition = [0.002, 0.005, 0.002]\nradius "
                "= 5e-4",
                "[[particles]] #<-\nname = \"a\"\nmaterial = \"glass\"\nposition = [0.002, 0.005, 0.002]",
                "particles.0.radius"},
        BadCase{"zero Young's modulus", "youngs_modulus = 5e6", "youngs_modulus = 0 #<-",
                "materials.0.youngs_modulus"},
        BadCase{"Poisson ratio 0.5", "poisson_ratio = 0.3", "poisson_ratio = 0.5 #<-",
                "materials.1.poisson_ratio"},
        BadCase{"negative density", "density = 2450.0", "density = -1.0 #<-", "materials.0.density"},
        BadCase{"duplicate material", "name = \"steel\"\nyoungs", "name = \"glass\" #<-\nyoungs",
                "materials.1.name"},
        BadCase{"negative friction", "sliding_friction = 0.2", "sliding_friction = -0.2 #<-",
                "interactions.0.sliding_friction"},
        BadCase{"restitution above one", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\nrestitution = 1.5 #<-", "interactions.1.restitution"},
        BadCase{"both damping settings", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\ndamping_ratio = 1.0\nrestitution = 0.5 #<-",
                "interactions.1.restitution"},
        BadCase{"unknown restitution model", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\nrestitution = 0.5\nrestitution_model = \"tsuji\" #<-",
                "interactions.1.restitution_model"},
        BadCase{"unknown contact model", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\ndamping_ratio = 1.0\nmodel = \"jkr\" #<-", "interactions.1.model"},
        BadCase{"stiffness given to a Hertz pair", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\ndamping_ratio = 1.0\nnormal_stiffness = 1e5 #<-",
                "interactions.1.normal_stiffness"},
        BadCase{
            "negative linear stiffness", "sliding_friction = 0.3\ndamping_ratio = 1.0",
            "sliding_friction = 0.3\ndamping_ratio = 0.5\nmodel = \"linear\"\nnormal_stiffness = -1e5 #<-",
            "interactions.1.normal_stiffness"},
        BadCase{"linear damping ratio of one", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\nmodel = \"linear\"\nnormal_stiffness = 1e5\ndamping_ratio = 1.0 #<-",
                "interactions.1.damping_ratio"},
        BadCase{"linear restitution too low", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\nmodel = \"linear\"\nnormal_stiffness = 1e5\nrestitution = 0.1 #<-",
                "interactions.1.restitution"},
        BadCase{"restitution model with linear", "sliding_friction = 0.3\ndamping_ratio = 1.0",
                "sliding_friction = 0.3\nmodel = \"linear\"\nnormal_stiffness = 1e5\nrestitution = 0.5\n"
                "restitution_model = \"hertz\" #<-",
                "interactions.1.restitution_model"},
        BadCase{"pair listed twice", "materials = [\"glass\", \"steel\"]",
                "materials = [\"glass\", \"glass\"] #<-", "interactions.1.materials"},
        BadCase{"unknown particle material", "name = \"a\"\nmaterial = \"glass\"",
                "name = \"a\"\nmaterial = \"sand\" #<-", "particles.0.material"},
        BadCase{"overlapping explicit particles", "position = [0.004, 0.005, 0.002]",
                "position = [0.0025, 0.005, 0.002] #<-", "particles.1.position"},
        BadCase{"particle outside the domain", "position = [0.002, 0.005, 0.002]",
                "position = [0.02, 0.005, 0.002] #<-", "particles.0.position"},
        BadCase{"particle inside a wall", "position = [0.002, 0.005, 0.002]",
                "position = [0.002, 0.005, 0.0003] #<-", "particles.0.position"},
        BadCase{"time step above Rayleigh", "duration = 1e-3", "duration = 1e-3\ntime_step = 1e-3 #<-",
                "simulation.time_step"},
        BadCase{"region too small for the count", "count = 40", "count = 4000 #<-", "generate.0.count"},
        BadCase{"count and solid fraction", "count = 40", "count = 40\nsolid_fraction = 0.1 #<-",
                "generate.0.solid_fraction"},
        BadCase{"radius_max below radius_min", "radius_max = 5e-4", "radius_max = 2e-4 #<-",
                "generate.0.radius_max"},
        BadCase{"non-orthogonal wall axes", "v = [0.0, 1.0, 0.0]", "v = [0.5, 1.0, 0.0] #<-", "walls.0.v"},
        BadCase{"unknown wall motion", "thickness = 1e-3", "thickness = 1e-3\nmotion = \"wobble\" #<-",
                "walls.0.motion"},
        BadCase{"velocity on a fixed wall", "thickness = 1e-3",
                "thickness = 1e-3\nvelocity = [0.0, 0.0, 1.0] #<-", "walls.0.velocity"},
        BadCase{"track name not found", "track = [\"a\", \"b\"]", "track = [\"a\", \"c\"] #<-",
                "output.track"},
        BadCase{"periodic flags of the wrong type", "max = [0.01, 0.01, 0.01]",
                "max = [0.01, 0.01, 0.01]\nperiodic = [1, 0, 0] #<-", "domain.periodic"},
        BadCase{"domain max below min", "max = [0.01, 0.01, 0.01]", "max = [0.01, -0.01, 0.01] #<-",
                "domain.max"}),
    [](const ::testing::TestParamInfo<BadCase>& param_info) {
      std::string name = param_info.param.what;
      for (char& ch : name)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return name;
    });

TEST(Scenario, LinearPairsTakeTheirStiffnessAndTheirOwnRestitution) {
  const std::string text =
      replaced(kBase, "sliding_friction = 0.3\ndamping_ratio = 1.0",
               "sliding_friction = 0.3\nmodel = \"linear\"\nnormal_stiffness = 1e5\nrestitution = 0.5");
  const Scenario sc = parse_scenario(text, "linear.toml");
  const PairParams& gs = sc.simulation.pairs(0, 1);
  EXPECT_EQ(gs.contact_model(), ContactModel::LinearSpringDashpot);
  EXPECT_DOUBLE_EQ(gs.normal_stiffness, 1e5);
  EXPECT_DOUBLE_EQ(gs.tangential_stiffness, 2.0 / 7.0 * 1e5);
  EXPECT_NEAR(linear::restitution_from_damping_ratio(gs.damping_ratio_normal), 0.5, 1e-12);
  EXPECT_EQ(sc.simulation.pairs(0, 0).contact_model(), ContactModel::HertzMindlin);
  // The glass pair stays Hertz: each bead's critical step is the smaller of its Rayleigh step and the
  // linear wall pair's sqrt(m / k_n).
  const Simulation& sim = sc.simulation;
  double expected = 0.0;
  for (std::size_t i = 0; i < sim.particles.size(); ++i) {
    const double d = std::min(rayleigh_time_step(sim.particles.radius[i], sim.pairs.material(0)),
                              std::sqrt(sim.particles.mass[i] / 1e5));
    expected = i == 0 ? d : std::min(expected, d);
  }
  EXPECT_DOUBLE_EQ(critical_time_step(sim.particles, sim.walls, sim.pairs), expected);
}

// Cases whose line is a section header rather than the edited line, checked separately.
TEST(Scenario, MissingPairIsLocatedAtTheInteractions) {
  const std::string text = replaced(
      kBase, "[[interactions]]\nmaterials = [\"glass\", \"steel\"]\nsliding_friction = 0.3\ndamping_ratio = 1.0\n", "");
  try {
    parse_scenario(text, "pair.toml");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind("pair.toml:" + std::to_string(line_of(text, "[[interactions]]")) + ": key 'interactions': ", 0), 0u)
        << msg;
    EXPECT_NE(msg.find("'glass' and 'steel'"), std::string::npos) << msg;
  }
}

TEST(Scenario, ServoWithoutGainIsLocatedAtItsWall) {
  const std::string text = replaced(kBase, "thickness = 1e-3", "thickness = 1e-3\nmotion = \"servo\"\ntarget_force = 1.0\nmax_speed = 0.1");
  try {
    parse_scenario(text, "servo.toml");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("servo.toml:" + std::to_string(line_of(text, "[[walls]]")) + ": key 'walls.0.gain': ", 0), 0u)
        << e.what();
  }
}

TEST(Scenario, SyntaxErrorNamesFileAndLine) {
  const std::string text = replaced(kBase, "duration = 1e-3", "duration = = 1e-3");
  try {
    parse_scenario(text, "syntax.toml");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("syntax.toml:2: TOML syntax error", 0), 0u) << e.what();
  }
}

TEST(Scenario, MissingFileIsAConfigError) {
  EXPECT_THROW(load_scenario("/nonexistent/scenario.toml"), ConfigError);
}

TEST(Overrides, ReplaceAndAddKeys) {
  const std::string text = replaced(kBase, "thickness = 1e-3", "thickness = 1e-3\nmotion = \"velocity\"\nvelocity = [0.0, 0.0, 0.0]");
  const Scenario sc = parse_scenario(text, "o.toml",
                                     {"simulation.duration=0.5", "materials.0.youngs_modulus=1e7",
                                      "walls.0.velocity=[0,0,-0.1]", "simulation.time_step_fraction = 0.1",
                                      "output.directory=runs/elsewhere", "generate.0.count=20"});
  EXPECT_DOUBLE_EQ(sc.duration, 0.5);
  EXPECT_DOUBLE_EQ(sc.simulation.pairs.material(0).youngs_modulus, 1e7);
  EXPECT_DOUBLE_EQ(sc.simulation.walls[0].velocity.z, -0.1);
  EXPECT_NEAR(sc.simulation.time_step, 0.1 * sc.simulation.critical_time_step(), 1e-18);
  EXPECT_EQ(sc.output.directory, "runs/elsewhere");
  EXPECT_EQ(sc.simulation.particles.size(), 22u);
  // The resolved table records the overrides.
  EXPECT_EQ(sc.resolved["simulation"]["duration"].value<double>(), 0.5);
}

TEST(Overrides, UnknownOrMalformedOverridesAreRefused) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"simulation.durationn=1", "unknown key 'durationn'"},
      {"simulations.duration=1", "unknown section 'simulations'"},
      {"walls.3.velocity=[0,0,1]", "past the end"},
      {"walls.velocity=[0,0,1]", "expected walls.INDEX.KEY"},
      {"simulation.duration", "expected key.path=value"},
      {"simulation.gravity=[0,0", "is not a TOML value"},
  };
  for (const auto& [text, reason] : cases) {
    try {
      parse_scenario(kBase, "o.toml", {text});
      ADD_FAILURE() << text << ": accepted";
    } catch (const ConfigError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("--set " + text + ": ", 0), 0u) << msg;
      EXPECT_NE(msg.find(reason), std::string::npos) << msg;
    }
  }
}

TEST(Overrides, BadOverrideValueIsLocatedAtTheOverride) {
  try {
    parse_scenario(kBase, "o.toml", {"simulation.duration=-1"});
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "--set simulation.duration=-1: key 'simulation.duration': must be positive (s)");
  }
}

TEST(Scenario, ResolvedScenarioRoundTrips) {
  const Scenario a = parse_scenario(kBase, "rt.toml", {"simulation.duration=0.000123456789012345"});
  const std::string written = format_scenario(a.resolved);
  const toml::table reread = toml::parse(written, std::string_view("written.toml"));
  EXPECT_TRUE(reread == a.resolved) << written;
  const Scenario b = parse_scenario(written, "rt.toml");
  EXPECT_EQ(b.simulation.particles.size(), a.simulation.particles.size());
  EXPECT_DOUBLE_EQ(b.duration, 0.000123456789012345);
  for (std::size_t i = 0; i < a.simulation.particles.size(); ++i)
    EXPECT_EQ(a.simulation.particles.position[i].z, b.simulation.particles.position[i].z);
}

// toml++ 3.3.0 writes a string with a newline as a '''literal''' even when it holds ''' and a key bare
// whatever it holds; the fuzzer found such a table that did not parse back. Every string that TOML can
// hold, keys that need quoting and sub-tables of any depth must come back unchanged.
TEST(Scenario, WrittenStringsAndKeysReadBackUnchanged) {
  const std::vector<std::string> strings = {
      "a\nb'''c", "a\\b\n''''''", "x\"y\nz", "'''", "\"\"\"", "tab\there", "\x01\x1f\x7f", "gl\xc3\xa1ss \xc3\xbf", "", "a\rb\r\n", std::string("nul\0inside", 11)};
  toml::table root;
  toml::table section;
  for (std::size_t k = 0; k < strings.size(); ++k) section.insert("s" + std::to_string(k), strings[k]);
  section.insert("key with spaces", 1);
  section.insert("quote\"and'apostrophe\n", 2);
  section.insert("", 3);
  root.insert("output", section);
  root.insert("odd section", toml::table{{"x", "y"}});
  // Sub-tables 300 deep (as dotted keys read them): toml++ refuses inline tables nested beyond 256.
  toml::table deep{{"leaf", 1}};
  for (int k = 0; k < 300; ++k) {
    toml::table outer{{"empty", toml::table{}}};
    outer.insert(std::to_string(k), std::move(deep));  // a digit key: GCC 12's -Wrestrict misfires on "d" + ...
    deep = std::move(outer);
  }
  root.insert("deep", std::move(deep));
  const std::string written = format_scenario(root);
  toml::table reread;
  ASSERT_NO_THROW(reread = toml::parse(written, std::string_view("written.toml"))) << written;
  EXPECT_TRUE(reread == root) << written;
  EXPECT_EQ(format_scenario(reread), written);
}

TEST(RunDirectory, RefusesToOverwriteEarlierResults) {
  const auto dir = fresh_dir("refuse");
  std::filesystem::create_directories(dir);
  { std::ofstream(dir / "series.csv") << "earlier results\n"; }
  Scenario sc = parse_scenario(kBase, "r.toml", {"output.directory=\"" + dir.string() + "\""});
  EXPECT_THROW(RunOutput(sc, false), ConfigError);
  std::ifstream in(dir / "series.csv");
  std::string kept;
  std::getline(in, kept);
  EXPECT_EQ(kept, "earlier results");
  EXPECT_NO_THROW(RunOutput(sc, true));
  std::filesystem::remove_all(dir);
}

TEST(RunDirectory, RunWritesCompleteFiles) {
  const auto dir = fresh_dir("run");
  Scenario sc = parse_scenario(kBase, "r.toml", {"output.directory=\"" + dir.string() + "\"", "simulation.duration=2e-4",
                                                         "simulation.time_step=1e-6"});
  RunStats stats;
  {
    RunOutput out(sc, false);
    EXPECT_TRUE(std::filesystem::exists(dir / "scenario.toml"));
    EXPECT_TRUE(std::filesystem::exists(dir / "series.csv.part"));
    stats = run_scenario(sc, out, nullptr);
  }
  EXPECT_EQ(stats.steps, steps_for(2e-4, sc.simulation.time_step));
  for (const char* name : {"scenario.toml", "series.csv", "trajectory.csv", "final_particles.csv", "summary.json"})
    EXPECT_TRUE(std::filesystem::exists(dir / name)) << name;
  EXPECT_FALSE(std::filesystem::exists(dir / "series.csv.part"));
  std::ifstream series(dir / "series.csv");
  std::string header, row;
  std::getline(series, header);
  EXPECT_NE(header.find(",floor_fz,floor_x,floor_y,floor_z"), std::string::npos) << header;
  int rows = 0;
  while (std::getline(series, row)) ++rows;
  EXPECT_EQ(rows, 3);  // t = 0, 1e-4 and the end (2e-4)
  std::ifstream traj(dir / "trajectory.csv");
  int lines = 0;
  for (std::string l; std::getline(traj, l);) ++lines;
  EXPECT_EQ(lines, 1 + 2 * 3);  // header + two tracked particles at three instants
  // The written scenario is itself a valid scenario.
  EXPECT_NO_THROW(load_scenario((dir / "scenario.toml").string(), {"output.directory=\"" + dir.string() + "/again\""}));
  std::filesystem::remove_all(dir);
}

TEST(Scenario, ServoPlatenAdvancesTowardsTheParticles) {
  // A platen facing down (normal -z) with nothing under it yet must move down, at gain x target.
  const std::string text = kBase + R"(
[[walls]]
name = "platen"
material = "steel"
center = [0.005, 0.005, 0.0101]
u = [0.0, 1.0, 0.0]
v = [1.0, 0.0, 0.0]
half_extent = [0.005, 0.005]
thickness = 1e-3
motion = "servo"
target_force = 1.0
gain = 0.01
max_speed = 0.02
)";
  Scenario sc = parse_scenario(text, "servo.toml", {"simulation.gravity=[0, 0, 0]"});
  sc.simulation.step();
  const Wall& platen = sc.simulation.walls[1];
  EXPECT_DOUBLE_EQ(platen.velocity.z, -0.01);
  EXPECT_DOUBLE_EQ(platen.velocity.x, 0.0);
}
