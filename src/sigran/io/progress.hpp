// Progress report of a run on stderr: percent done, simulated time, particle-steps per second and the
// time left. On a terminal one line is redrawn in place at most twice a second; otherwise (a log file,
// a CI job) a plain line is printed at every tenth of the run so the log stays short.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace sigran {

// "42 s", "3 min 12 s", "2 h 05 min".
std::string format_duration(double seconds);

class Progress {
 public:
  using Clock = std::chrono::steady_clock;
  // The run loop reads the clock only this often: cheap next to a step, fine enough for a display.
  static constexpr std::uint64_t check_every = 128;

  Progress(std::uint64_t total_steps, double dt, std::size_t particles, std::FILE* stream = stderr);

  void start(Clock::time_point now);
  void update(std::uint64_t step, Clock::time_point now);
  void finish(std::uint64_t step, Clock::time_point now);  // final state, newline-terminated

 private:
  void print(std::uint64_t step, double elapsed, bool final);

  std::uint64_t total_;
  double dt_;
  double particles_;
  std::FILE* stream_;
  bool terminal_;
  Clock::time_point start_{}, last_print_{};
  int next_tenth_ = 1;
};

}  // namespace sigran
