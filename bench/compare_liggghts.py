#!/usr/bin/python3
"""SiGran against LIGGGHTS 3.8 on the same dense, settled bed of glass beads, side by side.

For each bed size (default about 20 000 and about 100 000 beads): prepares (or reads from its cache) one
settled packing of the seed paper's beads in a closed steel box (bench/bed_scene.hpp), gives the same
positions to both codes with the closest common physics (Hertz, tangential history, constant-torque /
`cdt` rolling resistance, gravity, the same time step and skin, damping from one restitution coefficient
through LIGGGHTS's mapping, which SiGran offers as `restitution_model = "liggghts"`), then:

1. checks the physics: the contact forces of the first force evaluation from an identical state (the
   bed with seeded random velocities and spins) are dumped from both codes; the contact sets must be the
   same and the normal force of every contact, and the summed normal contact force of every particle, must
   agree to --tolerance (default 1e-6) relative. Where the damping beats the elastic force (nanometre
   overlaps at rest), LIGGGHTS's normal force pulls and ours is clamped at zero (docs/physics.md): those contacts
   are counted and ours must be zero there;
2. times a fixed number of steps in each code on 1 and 2 threads (OpenMP here, MPI ranks for LIGGGHTS),
   --repeats times each, interleaved, and prints the medians: particle-steps per second, peak resident
   memory, contacts per particle, and our ratio to LIGGGHTS. Both codes are bound alike, thread or rank k
   on core k (mpirun's default; OMP_PLACES=cores OMP_PROC_BIND=close here), and our 1-thread run is also
   timed on each other core: on a shared VM the cores need not be equal, and the slower one bounds what
   2 threads can give. With 2 threads, also 2 independent 1-thread runs at once, one per core: what the
   cores give when both are busy (they share a cache, memory and a host), which bounds it too. Each run
   first takes --warmup untimed steps (default 500), in both codes alike.

The table goes to stdout and, with --out, to a results file with the date, CPU and compiler. Exit status 1
when the force check fails. Run it on a quiet machine: every figure is a ratio measured in this one run.
Usage: bench/compare_liggghts.py [--sizes 20000,100000] [--steps 1000] [--repeats 3] [--out FILE]
"""

import argparse
import csv
import datetime
import json
import math
import os
import platform
import random
import shutil
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import liggghts_io  # noqa: E402

RESTITUTION = 0.16          # about the seed's beta = 1 (docs/physics.md)
ROLLING_LEVER_ARM = 5e-6    # m, the seed's mu_r
D50 = 1.01e-3               # m, the seed's median diameter: LIGGGHTS's dimensionless rolling coefficient
                            # is mu_r / R* at the median bead (R* = d50/4 between beads, d50/2 at a wall)
GLASS_E, GLASS_NU = 6.89e10, 0.21  # Pa, the beads' (both codes' defaults in this comparison)


def fail(msg):
    print("compare_liggghts: error: " + msg, file=sys.stderr)
    sys.exit(2)


def sh(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        fail("%s failed (exit %d): %s" % (" ".join(cmd), r.returncode, (r.stderr or r.stdout).strip()[-2000:]))
    return r.stdout


def read_bed(path):
    box, rows = None, []
    with open(path) as f:
        for line in f:
            if line.startswith("# box"):
                box = [float(v) for v in line.split()[2:5]]
            elif line.strip() and line[0] not in "#x":
                rows.append([float(v) for v in line.strip().split(",")])
    if box is None:
        fail(path + ": no '# box' line (write beds with sigran_bed)")
    return box, rows


def with_velocities(src, dst, seed, speed):
    """The bed with seeded random velocities (sd `speed` m/s per component) and spins (sd speed / 1 mm
    rad/s), written with repr() so that both codes read the same doubles."""
    box, rows = read_bed(src)
    rng = random.Random(seed)
    with open(dst, "w") as f:
        f.write("# box %r %r %r\n" % tuple(box))
        f.write("x,y,z,radius,vx,vy,vz,wx,wy,wz\n")
        for r in rows:
            v = [rng.gauss(0.0, speed) for _ in range(3)] + [rng.gauss(0.0, speed / 1e-3) for _ in range(3)]
            f.write(",".join(repr(x) for x in r[:4] + v) + "\n")
    return box, rows


def liggghts_params(box, dt, skin):
    return {
        "dt": dt,
        "skin": skin,
        "walls": {"xlo": 0.0, "xhi": box[0], "ylo": 0.0, "yhi": box[1], "zlo": 0.0, "zhi": box[2]},
        "restitution": RESTITUTION,
        "rolling_friction": (ROLLING_LEVER_ARM / (D50 / 4), ROLLING_LEVER_ARM / (D50 / 2)),
    }


def write_liggghts_data(bed_path, data_path):
    box, rows = read_bed(bed_path)
    vel = [r[4:7] for r in rows] if len(rows[0]) == 10 else None
    ang = [r[7:10] for r in rows] if len(rows[0]) == 10 else None
    liggghts_io.write_data(data_path, [r[:3] for r in rows], [r[3] for r in rows], (0.0, 0.0, 0.0), box, 2450.0,
                           velocities=vel, angular_velocities=ang)
    return box, len(rows)


def pair_forces_ours(path):
    """{(i, j): normal force on i} of the pair contacts in a `sigran_bed forces` CSV (walls left out)."""
    out = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            i, j = int(row["i"]), int(row["j"])
            if j == 0:
                continue  # a wall: LIGGGHTS cannot dump primitive-wall contacts
            fn = (float(row["fn_x"]), float(row["fn_y"]), float(row["fn_z"]))
            out[(i, j)] = fn
    return out


def normalise(contacts):
    """{(min id, max id): normal force on the smaller id}."""
    res = {}
    for (i, j), fn in contacts.items():
        res[(i, j) if i < j else (j, i)] = fn if i < j else tuple(-c for c in fn)
    return res


def force_check(sigran_bed, bed_path, work, tolerance, speed):
    """Pair contacts only: LIGGGHTS cannot dump primitive-wall contacts. Every difference is measured
    against the contact's |elastic| + |damping| normal force (the elastic part 4/3 E* sqrt(R*) delta^1.5 from
    the bed and LIGGGHTS's delta, the damping part LIGGGHTS's total minus it): the total can nearly vanish
    where the damping cancels the elastic force, and the elastic force is tiny where the damping dominates."""
    bed_v = os.path.join(work, "bed_velocities.csv")
    box, beads = with_velocities(bed_path, bed_v, 7, speed)
    ours_csv = os.path.join(work, "forces_sigran.csv")
    sh([sigran_bed, "forces", "--bed", bed_v, "--restitution", str(RESTITUTION), "--out", ours_csv])
    info = json.loads(sh([sigran_bed, "run", "--bed", bed_v, "--steps", "1", "--warmup", "0"]))
    data = os.path.join(work, "bed_velocities.data")
    _, n = write_liggghts_data(bed_v, data)
    dump = os.path.join(work, "forces_liggghts.txt")
    inp = os.path.join(work, "forces.in")
    liggghts_io.write_input(inp, data, liggghts_params(box, info["time_step_s"], info["skin_m"]), 0, dump_forces=dump)
    liggghts_io.run_liggghts(inp, 1, work)
    rows = liggghts_io.read_pair_dump(dump)
    lig = normalise({(int(r[0]), int(r[1])): tuple(r[2:5]) for r in rows})
    delta = {(min(int(r[0]), int(r[1])), max(int(r[0]), int(r[1]))): r[8] for r in rows}
    ours = normalise(pair_forces_ours(ours_csv))
    only_ours, only_lig = set(ours) - set(lig), set(lig) - set(ours)
    e_star = GLASS_E / (2.0 * (1.0 - GLASS_NU ** 2))
    sums_o, sums_l, scale = [[0.0] * 3 for _ in range(n + 1)], [[0.0] * 3 for _ in range(n + 1)], [0.0] * (n + 1)
    worst_contact, attractive, worst_clamped = 0.0, 0, 0.0
    for key in set(ours) | set(lig):
        i, j = key
        fo, fl = ours.get(key, (0.0, 0.0, 0.0)), lig.get(key, (0.0, 0.0, 0.0))
        ri, rj = beads[i - 1][3], beads[j - 1][3]
        r_eff = ri * rj / (ri + rj)
        dn = delta.get(key, ri + rj - math.dist(beads[i - 1][:3], beads[j - 1][:3]))
        elastic = 4.0 / 3.0 * e_star * math.sqrt(r_eff) * max(dn, 0.0) ** 1.5
        d = [beads[i - 1][k] - beads[j - 1][k] for k in range(3)]
        along = sum(a * b for a, b in zip(fl, d)) / math.sqrt(sum(c * c for c in d))  # signed, + pushes i off j
        magnitude = elastic + abs(along - elastic)
        if key in lig and along < 0.0:
            # Damping beats the elastic force: LIGGGHTS (limitForce off) pulls, SiGran clamps the normal
            # force at zero (docs/physics.md). Counted; ours must be zero (to the tolerance), and the particle
            # sums take LIGGGHTS's force clamped as well.
            attractive += 1
            worst_clamped = max(worst_clamped, math.sqrt(sum(c * c for c in fo)) / magnitude if magnitude > 0 else 0.0)
            fl = (0.0, 0.0, 0.0)
        elif key in ours and key in lig:
            diff = math.sqrt(sum((a - b) ** 2 for a, b in zip(fo, fl)))
            worst_contact = max(worst_contact, diff / magnitude if magnitude > 0 else diff)
        for k in range(3):  # every contact of each code, missing ones included
            sums_o[i][k] += fo[k]; sums_o[j][k] -= fo[k]
            sums_l[i][k] += fl[k]; sums_l[j][k] -= fl[k]
        scale[i] += magnitude; scale[j] += magnitude
    # Per particle: the summed normal contact force, relative to the sum of its contacts' magnitudes (a net
    # force near zero, a bead in equilibrium, would make a relative error of the net force meaningless).
    worst_particle = max((math.sqrt(sum((a - b) ** 2 for a, b in zip(sums_o[i], sums_l[i]))) / scale[i]
                          for i in range(1, n + 1) if scale[i] > 0), default=0.0)
    ok = (not only_ours and not only_lig and worst_contact <= tolerance and worst_particle <= tolerance
          and worst_clamped <= tolerance)
    return {"particles": n, "pair_contacts": len(ours), "only_sigran": len(only_ours), "only_liggghts": len(only_lig),
            "max_rel_contact": worst_contact, "max_rel_particle": worst_particle, "attractive": attractive,
            "max_rel_clamped": worst_clamped, "ok": ok}


def ours_command(sigran_bed, bed, steps, threads, core=None, warmup=0):
    # Under /usr/bin/time, as each LIGGGHTS rank is: getrusage() inside sigran_bed would report the peak of
    # this Python process too (Linux keeps ru_maxrss across the fork and exec), 40-150 MB more here.
    # Bound as mpirun binds LIGGGHTS's ranks (its default for 2 ranks or fewer: one rank per core from core
    # 0): thread k on core k. Unbound, a 1-thread run lands on either core, and the cores of a shared VM
    # need not be equal (on the AMD VM of 2026-12-18 core 1 ran both codes at 0.65-0.9x of core 0's speed
    # in one hour, 1.05-1.34x in another), so an unbound run compared with a bound LIGGGHTS measured the
    # core, not the code. core: this one core.
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_PLACES="cores", OMP_PROC_BIND="close")
    pin = [] if core is None else ["taskset", "-c", str(core)]
    cmd = pin + ["/usr/bin/time", "-f", "maxrss_kb %M", sigran_bed, "run", "--bed", bed, "--steps", str(steps),
                 "--warmup", str(warmup), "--threads", str(threads), "--restitution", str(RESTITUTION)]
    return cmd, env


def ours_result(cmd, returncode, stdout, stderr):
    if returncode != 0:
        fail("%s failed (exit %d): %s" % (" ".join(cmd), returncode, stderr.strip()[-2000:]))
    r = json.loads(stdout)
    rss = [int(m.group(1)) * 1024 for m in liggghts_io._RSS_RE.finditer(stderr)]
    return r["particle_steps_per_s"], (rss[-1] if rss else r["peak_rss_bytes"]), r


def run_ours(sigran_bed, bed, steps, threads, core=None, warmup=0):
    cmd, env = ours_command(sigran_bed, bed, steps, threads, core, warmup)
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    return ours_result(cmd, p.returncode, p.stdout, p.stderr)


def run_ours_at_once(sigran_bed, bed, steps, cores, warmup=0):
    """Independent 1-thread runs started together, one bound to each of `cores`: their summed rate is what
    these cores give when all of them are busy (a shared last-level cache, memory, the host's other guests),
    with nothing shared between the runs. It bounds what a team of len(cores) threads can give."""
    procs = []
    for c in cores:
        cmd, env = ours_command(sigran_bed, bed, steps, 1, c, warmup)
        procs.append((cmd, subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)))
    rates = []
    for cmd, p in procs:
        stdout, stderr = p.communicate()
        rates.append(ours_result(cmd, p.returncode, stdout, stderr)[0])
    return sum(rates)


def run_lig(work, data, box, n, dt, skin, steps, ranks, warmup=0):
    inp = os.path.join(work, "timed_%d.in" % ranks)
    liggghts_io.write_input(inp, data, liggghts_params(box, dt, skin), steps, ranks=ranks, warmup=warmup)
    r = liggghts_io.run_liggghts(inp, ranks, work)
    return n * steps / r["loop_seconds"], r["peak_rss_bytes"], r


def compiler():
    try:
        return subprocess.run(["c++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except OSError:
        return "unknown"


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def liggghts_version():
    return subprocess.run(["dpkg-query", "-W", "-f", "${Version}", "liggghts"], capture_output=True, text=True).stdout or "?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="20000,100000", help="bed sizes (beads), comma-separated")
    ap.add_argument("--bed", action="append", default=[], metavar="SIZE=CSV",
                    help="use this bed CSV for SIZE instead of preparing one (e.g. a series' sample, sigran_bed export); "
                         "a SIZE that --sizes does not name is added to it")
    ap.add_argument("--steps", type=int, default=1000, help="timed steps per run")
    ap.add_argument("--warmup", type=int, default=500,
                    help="untimed steps before the timed ones, in both codes alike (default 500; 0: from the bed at "
                         "rest). On the AMD VM of 2026-12-22 a core ran at full speed only after some 0.3-0.5 s of "
                         "work: without a warm-up, 2 threads ran the 20 000-bead bed's first 100 steps no faster than 1 "
                         "(1.64 ms/step both) and its 1000 steps at 0.85 ms/step, against 0.69 after a 1 s busy loop on "
                         "both cores; LIGGGHTS's ranks keep both cores busy through its setup, ours idles the second")
    ap.add_argument("--repeats", type=int, default=3, help="runs per code and thread count (median reported)")
    ap.add_argument("--threads", default="1,2", help="thread (rank) counts")
    ap.add_argument("--tolerance", type=float, default=1e-6, help="relative agreement of the normal forces")
    ap.add_argument("--check-speed", type=float, default=1e-4,
                    help="sd of the force check's random velocities, m/s (spins: this / 1 mm, rad/s)")
    ap.add_argument("--sigran-bed", default=os.path.join(ROOT, "build/release/bench/sigran_bed"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build/bench-liggghts"), help="beds, inputs, dumps")
    ap.add_argument("--label", default="", help="a note for the results file (what this build changed)")
    ap.add_argument("--out", help="results file to write (bench/results/DATE-liggghts-*.txt)")
    ap.add_argument("--skip-liggghts-timing", action="store_true", help="time SiGran only (after a change)")
    ap.add_argument("--check-only", action="store_true", help="the force check only, no timing (the test suite's use)")
    a = ap.parse_args()
    if a.warmup < 0:
        fail("--warmup %d: must be 0 or more (untimed steps)" % a.warmup)
    if not os.access(a.sigran_bed, os.X_OK):
        fail(a.sigran_bed + ": not built (cmake --preset release && cmake --build --preset release --target sigran_bed)")
    missing = [p for p in ("liggghts", "mpirun", "/usr/bin/time") if shutil.which(p) is None]
    if missing:
        if a.check_only:  # the test suite: skipped, not failed, on a machine without LIGGGHTS
            print("compare_liggghts: skipped: %s not found (apt-get install liggghts openmpi-bin time)" % ", ".join(missing))
            return 77
        fail("%s not found (apt-get install liggghts openmpi-bin time)" % ", ".join(missing))
    try:
        sizes = [int(s) for s in a.sizes.split(",") if s]
        threads = [int(t) for t in a.threads.split(",") if t]
        given = dict((int(k), v) for k, v in (b.split("=", 1) for b in a.bed))
        sizes += [k for k in given if k not in sizes]  # a --bed is timed even when --sizes does not name it
    except ValueError as e:
        fail("--sizes/--threads/--bed: %s" % e)
    os.makedirs(a.work, exist_ok=True)
    lines = []

    def out(s=""):
        print(s, flush=True)
        lines.append(s)

    out("# SiGran vs LIGGGHTS %s, %s" % (liggghts_version(), datetime.datetime.now().astimezone().isoformat(timespec="seconds")))
    out("# CPU: %s, %d cores; compiler: %s; sigran_bed: %s" % (cpu_model(), os.cpu_count(), compiler(), a.sigran_bed))
    commit = subprocess.run(["git", "-C", ROOT, "log", "-1", "--format=%h %s"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True).stdout.strip()
    out("# commit: %s%s" % (commit[:100], " (+ uncommitted changes)" if dirty else ""))
    if a.label:
        out("# " + a.label)
    out("# %d timed steps per run %s, median of %d runs; restitution %g (LIGGGHTS's mapping), "
        "rolling lever arm %g m (LIGGGHTS: mu_r / R* at d50)"
        % (a.steps, "after %d untimed ones in both codes" % a.warmup if a.warmup > 0 else "from the bed at rest",
           a.repeats, RESTITUTION, ROLLING_LEVER_ARM))
    all_ok = True
    for size in sizes:
        work = os.path.join(a.work, str(size))
        os.makedirs(work, exist_ok=True)
        bed = given.get(size) or os.path.join(a.work, "bed_%d.csv" % size)
        if not os.path.exists(bed):
            print("compare_liggghts: preparing a bed of %d beads (%s); minutes" % (size, bed), file=sys.stderr, flush=True)
            sh([a.sigran_bed, "prepare", "--count", str(size), "--out", bed])
        try:
            fc = force_check(a.sigran_bed, bed, work, a.tolerance, a.check_speed)
        except RuntimeError as e:  # LIGGGHTS or mpirun would not start: the machine, not the physics
            if a.check_only:
                print("compare_liggghts: skipped: LIGGGHTS did not run here: %s" % str(e).strip()[-500:])
                return 77
            raise
        all_ok &= fc["ok"]
        out("")
        out("## bed %s: %d beads" % (os.path.basename(bed), fc["particles"]))
        out("force check (first evaluation; random velocities, sd %g m/s, and spins; pair contacts, walls not dumpable "
            "from LIGGGHTS): %d pair contacts, %d only in SiGran, %d only in LIGGGHTS; normal force difference relative "
            "to |elastic| + |damping|: max per contact %.2e, per particle %.2e; %d contacts where damping beats the "
            "elastic force (LIGGGHTS pulls, SiGran clamps at 0; ours there: %.1e): %s"
            % (a.check_speed, fc["pair_contacts"], fc["only_sigran"], fc["only_liggghts"], fc["max_rel_contact"],
               fc["max_rel_particle"], fc["attractive"], fc["max_rel_clamped"],
               "PASS" if fc["ok"] else "FAIL (tolerance %g)" % a.tolerance))
        if a.check_only:
            continue
        box = read_bed(bed)[0]
        data = os.path.join(work, "bed.data")
        _, n = write_liggghts_data(bed, data)
        info = json.loads(sh([a.sigran_bed, "run", "--bed", bed, "--steps", "1", "--warmup", "0"]))
        dt, skin = info["time_step_s"], info["skin_m"]
        out("time step %.4g s, skin %.4g m; pair contacts per particle at rest %.3f" % (dt, skin, 2.0 * fc["pair_contacts"] / n))
        out("| code | threads | particle-steps/s | peak memory (MB) | contacts/particle | vs LIGGGHTS, same threads |")
        out("|---|---|---|---|---|---|")
        cores = os.cpu_count() or 1
        per_core = {}  # core -> our 1-thread rates bound there (core 0: the table's 1-thread runs)
        at_once = {}  # t -> summed rates of t independent 1-thread runs at once, one per core (run_ours_at_once)
        for t in threads:
            ours, lig = [], []
            for _ in range(a.repeats):  # interleaved, so that a drift of the machine hits both
                ours.append(run_ours(a.sigran_bed, bed, a.steps, t, warmup=a.warmup))
                if not a.skip_liggghts_timing:
                    lig.append(run_lig(work, data, box, n, dt, skin, a.steps, t, warmup=a.warmup))
                if t == 1:  # the other cores, to show whether they are equal (they bound the scaling)
                    for c in range(1, min(cores, max(threads))):
                        per_core.setdefault(c, []).append(run_ours(a.sigran_bed, bed, a.steps, 1, core=c, warmup=a.warmup)[0])
                elif t <= cores and threads[0] == 1:
                    at_once.setdefault(t, []).append(run_ours_at_once(a.sigran_bed, bed, a.steps, range(t), a.warmup))
            if t == 1:
                per_core[0] = [r[0] for r in ours]
            o_rate = statistics.median(r[0] for r in ours)
            o_mem = statistics.median(r[1] for r in ours)
            z = ours[-1][2]["contacts_per_particle"]
            if lig:
                l_rate = statistics.median(r[0] for r in lig)
                # A rank's /usr/bin/time line is now and then lost when mpirun exits first: such a run
                # has no memory figure; the median is over the runs that have one.
                mems = [r[1] for r in lig if r[1] is not None]
                l_mem = statistics.median(mems) if mems else None
                out("| LIGGGHTS | %d | %.3g | %s | - | 1 |" % (t, l_rate, "%.0f" % (l_mem / 1e6) if l_mem else "-"))
                out("| SiGran | %d | %.3g | %.0f | %.2f | %.2fx speed, %s memory |"
                    % (t, o_rate, o_mem / 1e6, z, o_rate / l_rate, "%.2fx" % (o_mem / l_mem) if l_mem else "-"))
            else:
                out("| SiGran | %d | %.3g | %.0f | %.2f | - |" % (t, o_rate, o_mem / 1e6, z))
            if t == threads[0]:
                base_rate = o_rate
            else:
                # Against the sum of the cores' own 1-thread rates too: the most t threads can give on
                # these cores when they are not equal.
                used = [statistics.median(per_core[c]) for c in range(t) if c in per_core]
                ideal = " (%.2f of the %.3g its cores give alone)" % (o_rate / sum(used), sum(used)) if len(used) == t else ""
                out("| SiGran | %d vs %d | %.2fx%s | | | |" % (t, threads[0], o_rate / base_rate, ideal))
                if t in at_once:  # threads[0] == 1
                    ceiling = statistics.median(at_once[t])
                    out("SiGran, %d independent 1-thread runs at once on cores 0-%d: %.3g particle-steps/s in all (%.2fx "
                        "the 1-thread rate: what these cores give busy together, nothing shared); %d threads reach %.2f of it"
                        % (t, t - 1, ceiling, ceiling / base_rate, t, o_rate / ceiling))
        for c in sorted(per_core):
            if c > 0:
                out("SiGran, 1 thread bound to core %d instead of core 0: %.3g particle-steps/s (%.2fx core 0's)"
                    % (c, statistics.median(per_core[c]), statistics.median(per_core[c]) / statistics.median(per_core[0])))
    if a.out:
        with open(a.out, "w") as f:
            f.write("\n".join(lines) + "\n")
        print("compare_liggghts: wrote " + a.out)
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
