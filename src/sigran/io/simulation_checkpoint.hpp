// Checkpoints of a simulation: the whole model and state, bit for bit (materials, particles, walls with
// their controllers, neighbour lists with contact history, books, clocks, the OpenMP team size). After
// load_simulation() the next step does exactly what the saved simulation's next step would have done,
// when the process runs the same build; the team size is restored, so any --threads gives the same bytes.
#pragma once

#include "sigran/core/binary_io.hpp"
#include "sigran/solver/simulation.hpp"

namespace sigran {

// Refuses a simulation whose last step's closing half kick is pending (std::logic_error).
void save_simulation(const Simulation& sim, BinaryWriter& out);
// Reads layouts 1 to 6 (older ones converted); refuses a foreign or inconsistent state (BinaryReader::fail).
void load_simulation(Simulation& sim, BinaryReader& in);

// The friend of Simulation and ForceEngine that reads and writes their private state.
struct SimulationCheckpoint {
  static void save(const Simulation& sim, BinaryWriter& out);
  static void load(Simulation& sim, BinaryReader& in);
};

}  // namespace sigran
