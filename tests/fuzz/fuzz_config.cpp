// libFuzzer target for the configuration readers (scripts/run-fuzz.sh; CMake option SIGRAN_FUZZ).
//
// Input: TOML text, optionally followed by "--set" overrides, each after a NUL byte:
//   TEXT \0 OVERRIDE \0 OVERRIDE ...
// Every input goes to both readers (no selector byte, so the examples/*.toml seeds are valid inputs of
// both): the direct shear configuration (parse_shear_config) and the scenario (parse_scenario, which also
// places the generated spheres and initialises the simulation, but never steps it; an input that asks
// for much work there, many spheres say, is capped first: see cheapen).
//
// The contract checked: a bad input ends in std::invalid_argument or std::runtime_error (ConfigError,
// toml::parse_error) whose what() is not empty. Anything else (another exception type, a crash, a sanitizer
// report, a hang) is a finding. A configuration that is accepted must also survive what the program does
// with it: its resolved table, written out as the run directory records it, reads back and is accepted.
//
// SIGRAN_FUZZ_ONE_LINE=1 in the environment also requires what() to be one line (the documented
// "FILE:LINE: key 'a.b': reason" form); off by default, as user text (names, keys) is quoted verbatim.
// SIGRAN_FUZZ_VERBOSE=1 prints each reader's verdict (to look at a reproducer: fuzz_config FILE).
#include <toml++/toml.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeinfo>
#include <vector>

#include "sigran/io/toml_reader.hpp"
#include "sigran/scene/scenario.hpp"
#include "sigran/shear/shear_config.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace {

const std::string kFile = "fuzz.toml";
constexpr std::size_t kMaxOverrides = 8;
// The scenario reader places the generated spheres, inverts restitutions and builds the neighbour lists:
// work that a valid scenario may make as large as it likes. Before the build, the fuzzer caps it (see
// cheapen): at most this many generated spheres and OpenMP threads.
constexpr double kMaxGeneratedSpheres = 1000.0;
constexpr std::int64_t kMaxThreads = 2;

bool env_flag(const char* name) {
  const char* v = std::getenv(name);
  return v && std::string_view(v) == "1";
}
bool one_line_required() {
  static const bool on = env_flag("SIGRAN_FUZZ_ONE_LINE");
  return on;
}
// SIGRAN_FUZZ_VERBOSE=1: each reader's verdict on stderr (to look at a reproducer or a seed).
void trace(const char* stage, std::string_view verdict) {
  static const bool on = env_flag("SIGRAN_FUZZ_VERBOSE");
  if (on) std::fprintf(stderr, "fuzz_config: %s: %.*s\n", stage, static_cast<int>(verdict.size()), verdict.data());
}

[[noreturn]] void finding(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_config: %s: %s\n", what, detail.c_str());
  std::abort();
}

void check_message(const std::exception& e) {
  const std::string_view what = e.what();
  if (what.empty()) finding("exception without a message", typeid(e).name());
  if (one_line_required() && what.find('\n') != std::string_view::npos) finding("message of several lines", e.what());
}

// Runs f; a documented refusal returns false, an undocumented exception type escapes (libFuzzer reports
// it as a deadly signal via std::terminate, with the type in the message).
template <class F>
bool accepted(const char* stage, F&& f) {
  try {
    f();
    trace(stage, "accepted");
    return true;
  } catch (const std::invalid_argument& e) {
    trace(stage, e.what());
    check_message(e);
  } catch (const std::logic_error& e) {
    finding("std::logic_error (a reader bug, not a refusal)", e.what());
  } catch (const std::runtime_error& e) {  // ConfigError, toml::parse_error
    trace(stage, e.what());
    check_message(e);
  }
  return false;
}

std::optional<double> number(const toml::node* n) {
  if (!n) return std::nullopt;
  if (const auto* f = n->as_floating_point()) return f->get();
  if (const auto* i = n->as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}

// Lowers, in the (already overridden) table, what would make parse_scenario slow without making it any
// less valid: a larger team than kMaxThreads, restitution_model = "hertz" (the default: e(beta) inverted
// by bisection over an RK4 integration of the contact, about 1 s per [[interactions]] entry in a release
// build, several under the sanitizers; "liggghts" is closed-form), more than kMaxGeneratedSpheres spheres
// to generate (count, or solid_fraction x region volume / smallest sphere). Returns whether it changed
// anything. Values of the wrong type are left alone: the reader refuses them before it does the work.
bool cheapen(toml::table& root) {
  bool changed = false;
  if (toml::table* sim = root["simulation"].as_table())
    if (auto* th = sim->get_as<std::int64_t>("threads"); th && th->get() > kMaxThreads) {
      *th = 1;
      changed = true;
    }
  if (toml::array* inter = root["interactions"].as_array())
    for (toml::node& e : *inter)
      if (toml::table* t = e.as_table(); t && t->contains("restitution")) {
        const toml::node* model = t->get("restitution_model");
        if (!model || (model->is_string() && *model->value<std::string>() == "hertz")) {
          t->insert_or_assign("restitution_model", "liggghts");
          changed = true;
        }
      }
  if (toml::array* gen = root["generate"].as_array())
    for (toml::node& e : *gen) {
      toml::table* t = e.as_table();
      if (!t) continue;
      if (auto* c = t->get_as<std::int64_t>("count")) {
        if (static_cast<double>(c->get()) > kMaxGeneratedSpheres) {
          *c = static_cast<std::int64_t>(kMaxGeneratedSpheres);
          changed = true;
        }
        continue;
      }
      const auto sf = number(t->get("solid_fraction"));
      const auto r_min = number(t->get("radius_min"));
      const toml::array* lo = t->get_as<toml::array>("region_min");
      const toml::array* hi = t->get_as<toml::array>("region_max");
      if (!sf || !r_min || !lo || !hi || lo->size() != 3 || hi->size() != 3 || !(*r_min > 0.0)) continue;
      double volume = 1.0;
      for (std::size_t k = 0; k < 3; ++k) {
        const auto a = number(lo->get(k)), b = number(hi->get(k));
        volume *= (a && b) ? std::fabs(*b - *a) : 0.0;
      }
      const double spheres = std::fabs(*sf) * volume / (4.0 / 3.0 * std::numbers::pi * *r_min * *r_min * *r_min);
      if (!(spheres <= kMaxGeneratedSpheres)) {  // also NaN, inf
        t->insert_or_assign("solid_fraction", std::isfinite(spheres) ? *sf * kMaxGeneratedSpheres / spheres : 1e-9);
        changed = true;
      }
    }
  return changed;
}

void fuzz_shear(std::string_view text, const std::vector<std::string>& overrides) {
  sigran::ShearSeriesConfig cfg;
  if (!accepted("shear config", [&] { cfg = sigran::parse_shear_config(text, kFile, overrides); })) return;
  // The run directory records the resolved table as format_toml writes it (apps/sigran.cpp); rereading it, without
  // the overrides it already holds, must be accepted too.
  const std::string resolved = sigran::format_toml(cfg.resolved, sigran::shear_config_schema());
  try {
    (void)sigran::parse_shear_config(resolved, kFile);
  } catch (const std::exception& e) {
    finding("the resolved configuration does not read back", std::string(e.what()) + "\n--- resolved:\n" + resolved);
  }
}

void fuzz_scenario(std::string_view text, const std::vector<std::string>& overrides) {
  // The text stages alone first (cheap): syntax, then the overrides against the scenario schema.
  toml::table root;
  if (!accepted("scenario text and overrides", [&] {
        root = sigran::parse_toml(text, kFile);
        sigran::apply_overrides(root, overrides);
      }))
    return;
  // The canonical writer must produce TOML for any table the overrides accept.
  const std::string formatted = sigran::format_scenario(root);
  toml::table reread;
  try {
    reread = sigran::parse_toml(formatted, kFile);
  } catch (const std::exception& e) {
    finding("format_scenario wrote text that does not parse", std::string(e.what()) + "\n--- written:\n" + formatted);
  }
  // ...and it must read back to the same table (== is false for NaN: then written again, the same text).
  const bool has_nan = formatted.find("nan") != std::string::npos;
  if (!has_nan && !(reread == root))
    finding("format_scenario's text reads back to another table", "--- written:\n" + formatted);
  if (const std::string again = sigran::format_scenario(reread); again != formatted)
    finding("format_scenario's text reads back to another text", "--- written:\n" + formatted + "\n--- again:\n" + again);
  // Built from the input as given when that is cheap; else from the capped table, written out (its
  // overrides already applied), so that the build is fuzzed for every input the text stages accept.
  const bool capped = cheapen(root);
  const std::string capped_text = capped ? sigran::format_scenario(root) : std::string();
  sigran::Scenario sc;
  const bool ok = accepted(capped ? "scenario (capped)" : "scenario", [&] {
    sc = capped ? sigran::parse_scenario(capped_text, kFile) : sigran::parse_scenario(text, kFile, overrides);
  });
#ifdef _OPENMP
  omp_set_num_threads(1);  // the reader applies simulation.threads process-wide: do not carry it over
#endif
  if (!ok) return;
  // What a run records (scenario.toml) must rerun: read back, the scenario is accepted as it was.
  const std::string recorded = sigran::format_scenario(sc.resolved);
  try {
    (void)sigran::parse_scenario(recorded, kFile);
  } catch (const std::exception& e) {
    finding("the recorded scenario does not read back", std::string(e.what()) + "\n--- recorded:\n" + recorded);
  }
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
#ifdef _OPENMP
  omp_set_num_threads(1);
#endif
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  std::size_t end = input.find('\0');
  const std::string_view text = input.substr(0, end);
  std::vector<std::string> overrides;
  while (end != std::string_view::npos && overrides.size() < kMaxOverrides) {
    const std::size_t begin = end + 1;
    end = input.find('\0', begin);
    overrides.emplace_back(input.substr(begin, end == std::string_view::npos ? std::string_view::npos : end - begin));
  }
  fuzz_shear(text, overrides);
  fuzz_scenario(text, overrides);
  return 0;
}
