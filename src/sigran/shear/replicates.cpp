// Replicate runner (see replicates.hpp): child processes of the sigran program, one series each, then
// the statistics over them.
#include "sigran/shear/replicates.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <ostream>
#include <stdexcept>
#include <thread>

#include "sigran/io/atomic_file.hpp"
#include "sigran/io/progress.hpp"
#include "sigran/shear/direct_shear.hpp"
#include "sigran/shear/series.hpp"

namespace sigran {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Child {
  int replicate = 0;  // 1-based
  pid_t pid = -1;
  Clock::time_point start;
};

// Starts `program args...` with stdout and stderr appended to `log_file`, in a process group of its
// own: a Ctrl-C at the terminal reaches this process only, which stops each child once (a second
// signal would kill a child while it writes its checkpoint).
pid_t spawn(const fs::path& program, const std::vector<std::string>& args, const fs::path& log_file) {
  std::vector<std::string> argv_store{program.string()};
  argv_store.insert(argv_store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_store) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int fd = ::open(log_file.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0)
    throw std::runtime_error(fmt::format("cannot open {}: {}", log_file.string(), std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    throw std::runtime_error(fmt::format("cannot start a replicate process: {}", std::strerror(errno)));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::dup2(fd, STDOUT_FILENO);
    ::dup2(fd, STDERR_FILENO);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  ::close(fd);
  return pid;
}

std::string exit_text(int status) {
  if (WIFEXITED(status)) return fmt::format("exit {}", WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return fmt::format("killed by signal {}", WTERMSIG(status));
  return "stopped";
}

}  // namespace

ReplicateOutcome run_replicates(const ReplicateRequest& req, std::ostream& log) {
  if (req.replicates < 1) throw std::invalid_argument("replicates must be at least 1");
  const fs::path checkpoints = req.directory / "checkpoint";
  if (req.resume) {
    if (!fs::is_directory(checkpoints))
      throw std::invalid_argument("run directory " + req.directory.string() +
                                  " has no checkpoint/ directory: nothing to resume");
  } else if (fs::exists(req.directory) && !fs::is_empty(req.directory) && !req.force) {
    throw std::invalid_argument(
        "run directory " + req.directory.string() +
        " exists and is not empty; choose another with --out, or --force (or sigran resume " +
        req.directory.string() + " to continue it)");
  }
  if (!req.resume) {
    // A fresh run into an old directory: no earlier replicate may be mixed into this one's results.
    fs::remove_all(checkpoints);
    for (int k = 1; fs::exists(req.directory / fmt::format("replicate_{}", k)); ++k)
      fs::remove_all(req.directory / fmt::format("replicate_{}", k));
  }
  fs::create_directories(checkpoints);
  if (!req.resume) write_atomically(req.directory / "config.toml", {req.resolved_config});
  const auto t0 = Clock::now();

  // Children in replicate order; `jobs` of them at a time.
  std::vector<int> pending;
  for (int k = 1; k <= req.replicates; ++k) {
    if (req.resume && fs::exists(checkpoints / fmt::format("replicate_{}.done", k))) {
      log << fmt::format("replicate {}/{}: complete before the stop\n", k, req.replicates);
      continue;
    }
    pending.push_back(k);
  }
  log << fmt::format(
             "{} replicate{} to run, {} at a time on {} thread{} each; their output in "
             "{}/replicate_<k>.log\n",
             pending.size(), pending.size() == 1 ? "" : "s", std::min<std::size_t>(pending.size(), req.jobs),
             req.threads_per_job, req.threads_per_job == 1 ? "" : "s", req.directory.string())
      << std::flush;
  std::vector<Child> running;
  std::vector<std::string> failures;
  std::size_t next = 0, finished = 0;
  bool stopping = false;
  auto last_report = Clock::now();
  while (next < pending.size() || !running.empty()) {
    if (!stopping && req.stop_requested && req.stop_requested()) {
      stopping = true;
      for (const Child& c : running) ::kill(c.pid, SIGTERM);
    }
    while (!stopping && next < pending.size() && running.size() < static_cast<std::size_t>(req.jobs)) {
      const int k = pending[next++];
      const fs::path dir = req.directory / fmt::format("replicate_{}", k);
      const std::string threads = std::to_string(req.threads_per_job);
      const std::string minutes = fmt::format("{}", req.checkpoint_minutes);
      std::vector<std::string> args;
      if (fs::is_directory(dir / "checkpoint") && fs::exists(dir / "config.toml")) {
        args = {"resume", dir.string(), "--threads", threads, "--quiet", "--checkpoint-minutes", minutes};
      } else {
        args = {"shear",
                (req.directory / "config.toml").string(),
                "--set",
                "test.replicates=1",
                "--set",
                fmt::format("sample.seed={}", req.first_seed + static_cast<std::uint64_t>(k - 1)),
                "--out",
                dir.string(),
                "--threads",
                threads,
                "--quiet",
                "--force",
                "--checkpoint-minutes",
                minutes};
      }
      Child c;
      c.replicate = k;
      c.start = Clock::now();
      c.pid = spawn(req.program, args, req.directory / fmt::format("replicate_{}.log", k));
      log << fmt::format("replicate {}/{}: {} (seed {})\n", k, req.replicates,
                         args.front() == "resume" ? "resumed" : "started",
                         req.first_seed + static_cast<std::uint64_t>(k - 1))
          << std::flush;
      running.push_back(c);
    }
    bool reaped = false;
    for (std::size_t i = 0; i < running.size(); ++i) {
      int status = 0;
      const pid_t r = ::waitpid(running[i].pid, &status, WNOHANG);
      if (r == 0 || (r < 0 && errno == EINTR)) continue;
      const Child c = running[i];
      running.erase(running.begin() + static_cast<std::ptrdiff_t>(i--));
      reaped = true;
      const double seconds = std::chrono::duration<double>(Clock::now() - c.start).count();
      if (r > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0) {
        write_atomically(checkpoints / fmt::format("replicate_{}.done", c.replicate), {"complete\n"});
        ++finished;
        log << fmt::format("replicate {}/{}: done in {} ({} of {} to run)\n", c.replicate, req.replicates,
                           format_duration(seconds), finished, pending.size())
            << std::flush;
      } else if (!stopping) {
        failures.push_back(fmt::format("replicate {} failed ({}; see {}/replicate_{}.log)", c.replicate,
                                       r > 0 ? exit_text(status) : std::string("lost"),
                                       req.directory.string(), c.replicate));
        log << failures.back() << '\n' << std::flush;
      }
    }
    if (!reaped) std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (!req.quiet && Clock::now() - last_report > std::chrono::minutes(5) && !running.empty()) {
      last_report = Clock::now();
      log << fmt::format("replicates: {} running, {} done, {} waiting, {} elapsed\n", running.size(),
                         finished, pending.size() - next,
                         format_duration(std::chrono::duration<double>(last_report - t0).count()))
          << std::flush;
    }
  }
  if (stopping) throw Interrupted("interrupted: every running replicate wrote its checkpoint");
  if (!failures.empty()) throw std::runtime_error(failures.front());

  // The statistics, from every replicate's reductions as they were written.
  ReplicateOutcome out;
  std::vector<std::vector<ShearResult>> series;
  std::vector<ShearResult> all;
  std::vector<std::string> curves;
  std::size_t missing_total = 0;
  for (int k = 1; k <= req.replicates; ++k) {
    const fs::path dir = req.directory / fmt::format("replicate_{}", k);
    std::size_t missing = 0;
    series.push_back(read_series_results(dir, req.normal_stresses, missing));
    missing_total += missing;
    for (const ShearResult& r : series.back()) {
      all.push_back(r);
      curves.push_back(fmt::format("replicate_{}/test_{}/shear.csv", k, stress_label(r.normal_stress_pa)));
    }
  }
  out.wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (missing_total > 0) {
    log << fmt::format(
        "{} test{} without a reduction (shear.max_steps): no table; replicates done in {}; results "
        "in {}\n",
        missing_total, missing_total == 1 ? "" : "s", format_duration(out.wall_seconds),
        req.directory.string());
    return out;
  }
  out.summary = summarise_replicates(series);
  out.table = true;
  const std::string md = replicate_table_markdown(out.summary);
  write_atomically(req.directory / "table3.md", {"# Direct shear series, replicates\n\n" + md});
  write_atomically(req.directory / "table3.csv", {replicate_table_csv(out.summary)});
  write_atomically(req.directory / "replicates.json", {replicate_table_json(out.summary)});
  const std::optional<Envelope> with_c = out.summary.has_cohesion_fit
                                             ? std::optional<Envelope>(out.summary.with_cohesion.envelope)
                                             : std::nullopt;
  const std::optional<Envelope> origin = out.summary.through_origin.envelope;
  write_atomically(req.directory / "summary.json", {table3_json(all, with_c, origin, curves)});
  write_atomically(req.directory / "envelopes.csv", {envelopes_csv(with_c, origin)});
  log << '\n' << md << '\n';
  if (!req.plot_script.empty()) {
    const std::string cmd = "/usr/bin/python3 '" + req.plot_script + "' '" + req.directory.string() + "'";
    const bool figures = std::system(cmd.c_str()) == 0;
    log << (figures ? "figures: figure2_stress_ratio_dilation.png (every replicate), "
                      "figure3_failure_envelope.png\n"
                    : "figures not made (needs Debian's python3-matplotlib); the CSV files hold the data\n");
  }
  out.wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  log << fmt::format("replicates done in {}; results in {}\n", format_duration(out.wall_seconds),
                     req.directory.string());
  return out;
}

}  // namespace sigran
