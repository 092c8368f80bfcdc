// Benchmark "dense_bed" (bed_scene.hpp): particle-steps per second of the whole step (integration,
// neighbour lists, Hertz-Mindlin with rolling resistance, walls, energy books) on a settled packing of
// about 20 000 glass beads at real stiffness, on 1 and 2 threads, with the contacts per particle.
// Environment: SIGRAN_BENCH_BEADS changes the count (default 20000).
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cstdlib>
#include <string>

#include "bed_scene.hpp"
#include "sigran/measure/packing.hpp"

namespace {

std::size_t bead_count() {
  const char* env = std::getenv("SIGRAN_BENCH_BEADS");
  return env ? std::stoul(env) : 20000;
}

void DenseBed(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  omp_set_num_threads(threads);
  sigran::bench::BedSpec spec;
  spec.count = bead_count();
  sigran::Simulation sim =
      sigran::bench::dense_bed(spec, std::string(SIGRAN_BENCH_DIR) + "/dense_bed_" + std::to_string(spec.count) + ".csv");
  sim.initialise();
  sim.run(500);  // contact history re-forms; not timed
  constexpr int kStepsPerIteration = 100;
  double seconds = 0.0;
  std::uint64_t steps = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    sim.run(kStepsPerIteration);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    steps += kStepsPerIteration;
  }
  const double n = static_cast<double>(sim.particles.size());
  state.counters["particles"] = n;
  state.counters["threads"] = threads;
  state.counters["p_steps_per_s"] = n * static_cast<double>(steps) / seconds;
  state.counters["contacts_per_particle"] =
      sigran::coordination_number(sim.particles, sim.neighbors().pairs, sim.domain, false);
  state.counters["dt_s"] = sim.time_step;
  state.counters["lost"] = static_cast<double>(sim.lost_particles());
}

}  // namespace

BENCHMARK(DenseBed)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(5.0);

BENCHMARK_MAIN();
