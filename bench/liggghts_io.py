"""Input/output helpers to run LIGGGHTS 3.8 beside SiGran on the same bed.

Python 3, standard library only.  Four entry points:

    write_data(path, positions, radii, box_lo, box_hi, density,
               velocities=None, angular_velocities=None)
    write_input(path, data_file, params, steps, dump_forces=None,
                count_contacts=False, ranks=1)
    run_liggghts(input_path, ranks, cwd)          -> dict
    read_pair_dump(path)                           -> list of tuples

Conventions (checked against LIGGGHTS-PUBLIC 3.8.0, the Debian build):

* ``atom_style granular`` data file: ``Atoms`` lines are
  ``id type diameter density x y z``; ``Velocities`` lines are
  ``id vx vy vz wx wy wz``.  Atom ids are 1..N in input order, all beads are
  atom type 1; the file declares 2 atom types, type 2 being the wall material.
* Contact model: ``pair_style gran model hertz tangential history
  rolling_friction cdt`` and the same model on six primitive walls.  The
  rolling coefficient is dimensionless (torque = coeff * R* * kn * delta,
  i.e. coefficient x R* x elastic |Fn|).  Damping comes from restitution
  coefficients (beta = ln e / sqrt(ln^2 e + pi^2)).
* ``dump local`` of ``compute pair/gran/local id force force_normal delta``:
  LIGGGHTS writes the columns in a fixed order whatever the keyword order:
  id_i id_j periodic_flag  fx fy fz  fnx fny fnz  delta.  The force is the
  one acting on atom id_i (total: normal elastic+damping, tangential), the
  contact is re-evaluated at dump time with the current positions and
  velocities (shear history read, not advanced), each contact appears once
  even across MPI ranks.

``params`` (dict) keys, SI units; the ones without a default are required:

    dt                 time step [s]                                (required)
    walls              dict xlo xhi ylo yhi zlo zhi, wall positions [m]  (required)
    restitution        e, or (e_grain_grain, e_grain_wall)          (required)
    rolling_friction   dimensionless, or (gg, gw)                   (required)
    youngs_modulus     (E_grain, E_wall)        default (6.89e10, 2.0e11)
    poisson_ratio      (nu_grain, nu_wall)      default (0.21, 0.3)
    friction           (mu_gg, mu_gw)           default (0.2, 0.3)
    skin               neighbour skin [m]       default 1e-4
    gravity            [m/s^2], along -z        default 9.81
    near_gap           optional [m]: with count_contacts, also count pairs
                       whose gap is below this (compute contact/atom skin)
"""

import os
import re
import subprocess

__all__ = ["write_data", "write_input", "run_liggghts", "read_pair_dump",
           "DEFAULT_PARAMS", "PAIR_DUMP_COLUMNS"]

DEFAULT_PARAMS = {
    "youngs_modulus": (6.89e10, 2.0e11),   # type 1 glass, type 2 steel wall
    "poisson_ratio": (0.21, 0.3),
    "friction": (0.2, 0.3),                # grain-grain, grain-wall
    "skin": 1.0e-4,
    "gravity": 9.81,
}

REQUIRED_PARAMS = ("dt", "walls", "restitution", "rolling_friction")

# Column order of compute pair/gran/local with "id force force_normal delta"
# (order fixed by compute_pair_gran_local.cpp, not by the keyword order).
PAIR_DUMP_COLUMNS = ("id_i", "id_j", "periodic", "f_x", "f_y", "f_z",
                     "fn_x", "fn_y", "fn_z", "delta")

_LOOP_RE = re.compile(
    r"Loop time of\s+(\S+)\s+on\s+(\d+)\s+procs\s+for\s+(\d+)\s+steps\s+"
    r"with\s+(\d+)\s+atoms")
_RSS_RE = re.compile(r"maxrss_kb\s+(\d+)")
_MARK_RE = re.compile(r"^SIGRAN_(\w+)\s+(\S+)\s*$", re.M)


def _g(x):
    """Full-precision float text."""
    return "%.17g" % float(x)


def _triple(v, what):
    t = tuple(float(c) for c in v)
    if len(t) != 3:
        raise ValueError("%s must have 3 components, got %r" % (what, v))
    return t


# ---------------------------------------------------------------------------
# data file
# ---------------------------------------------------------------------------

def write_data(path, positions, radii, box_lo, box_hi, density,
               velocities=None, angular_velocities=None):
    """Write a LIGGGHTS ``atom_style granular`` data file.

    positions: N (x, y, z); radii: N radii [m]; box_lo/box_hi: (x, y, z);
    density: scalar or N values [kg/m^3]; velocities / angular_velocities:
    optional N (vx, vy, vz) / (wx, wy, wz).  When either is given a
    Velocities section is written (missing one filled with zeros).
    Atom ids are 1..N in input order, type 1; 2 atom types are declared.
    Raises ValueError if a centre lies outside the box (boundary f f f would
    lose it).
    """
    pos = [_triple(p, "position") for p in positions]
    n = len(pos)
    rad = [float(r) for r in radii]
    if len(rad) != n:
        raise ValueError("radii: %d values for %d positions" % (len(rad), n))
    if hasattr(density, "__len__"):
        rho = [float(d) for d in density]
        if len(rho) != n:
            raise ValueError("density: %d values for %d positions"
                             % (len(rho), n))
    else:
        rho = [float(density)] * n
    lo = _triple(box_lo, "box_lo")
    hi = _triple(box_hi, "box_hi")
    for k in range(3):
        if not hi[k] > lo[k]:
            raise ValueError("box_hi must exceed box_lo in every direction")
    for i, p in enumerate(pos):
        for k in range(3):
            if not lo[k] <= p[k] <= hi[k]:
                raise ValueError("particle %d (id %d) lies outside the box: %r"
                                 % (i, i + 1, p))
        if rad[i] <= 0.0 or rho[i] <= 0.0:
            raise ValueError("particle %d: radius and density must be > 0" % i)

    vel = None
    if velocities is not None or angular_velocities is not None:
        v = ([_triple(x, "velocity") for x in velocities]
             if velocities is not None else [(0.0, 0.0, 0.0)] * n)
        w = ([_triple(x, "angular velocity") for x in angular_velocities]
             if angular_velocities is not None else [(0.0, 0.0, 0.0)] * n)
        if len(v) != n or len(w) != n:
            raise ValueError("velocities must have one row per particle")
        vel = (v, w)

    out = []
    out.append("LIGGGHTS data file (atom_style granular) written by "
               "bench/liggghts_io.py\n\n")
    out.append("%d atoms\n" % n)
    out.append("2 atom types\n\n")
    out.append("%s %s xlo xhi\n" % (_g(lo[0]), _g(hi[0])))
    out.append("%s %s ylo yhi\n" % (_g(lo[1]), _g(hi[1])))
    out.append("%s %s zlo zhi\n\n" % (_g(lo[2]), _g(hi[2])))
    out.append("Atoms\n\n")
    for i in range(n):
        x, y, z = pos[i]
        out.append("%d 1 %s %s %s %s %s\n" % (
            i + 1, _g(2.0 * rad[i]), _g(rho[i]), _g(x), _g(y), _g(z)))
    if vel is not None:
        out.append("\nVelocities\n\n")
        v, w = vel
        for i in range(n):
            out.append("%d %s %s %s %s %s %s\n" % (
                i + 1, _g(v[i][0]), _g(v[i][1]), _g(v[i][2]),
                _g(w[i][0]), _g(w[i][1]), _g(w[i][2])))
    with open(path, "w") as f:
        f.write("".join(out))


# ---------------------------------------------------------------------------
# input script
# ---------------------------------------------------------------------------

def _pair_of(value, what):
    """(grain-grain, grain-wall) from a scalar or a 2-sequence."""
    if hasattr(value, "__len__"):
        t = tuple(float(c) for c in value)
        if len(t) != 2:
            raise ValueError("%s: give a scalar or (grain-grain, grain-wall)"
                             % what)
        return t
    return (float(value), float(value))


def _typepair(gg, gw):
    # 2x2 matrix, row-major: (1,1) (1,2) (2,1) (2,2); wall-wall never used.
    return "2 %s %s %s %s" % (_g(gg), _g(gw), _g(gw), _g(gw))


def _merged(params):
    p = dict(DEFAULT_PARAMS)
    p.update(params)
    missing = [k for k in REQUIRED_PARAMS if k not in p]
    if missing:
        raise ValueError("params lacks required keys: %s" % ", ".join(missing))
    walls = p["walls"]
    for k in ("xlo", "xhi", "ylo", "yhi", "zlo", "zhi"):
        if k not in walls:
            raise ValueError("params['walls'] lacks %r" % k)
    return p


def write_input(path, data_file, params, steps, dump_forces=None,
                count_contacts=False, ranks=1, warmup=0):
    """Write a LIGGGHTS input script.

    Without dump_forces: (optional contact count in a ``run 0``), an untimed
    ``run warmup`` where warmup > 0, then the timed ``run steps``; thermo
    prints at the first and last step only.
    With dump_forces (a path): a ``run 0`` at the initial state whose only
    output is one ``dump local`` of compute pair/gran/local
    (``id force force_normal delta``) written to that path at step 0; no
    timed run follows.  count_contacts: a ``run 0`` at the initial state prints
    ``SIGRAN_MEAN_CONTACTS <z>``, the mean number of touching particle-particle
    contacts per particle (compute contact/atom averaged over atoms; walls not
    counted); with params['near_gap'] also ``SIGRAN_MEAN_NEAR_CONTACTS``
    (gap < near_gap).  The computes are deleted before the timed run.
    ranks > 1 adds ``processors * * 1``.
    """
    p = _merged(params)
    steps = int(steps)
    if steps < 0:
        raise ValueError("steps must be >= 0")
    E = _pair_of(p["youngs_modulus"], "youngs_modulus")
    nu = _pair_of(p["poisson_ratio"], "poisson_ratio")
    e_gg, e_gw = _pair_of(p["restitution"], "restitution")
    mu_gg, mu_gw = _pair_of(p["friction"], "friction")
    mr_gg, mr_gw = _pair_of(p["rolling_friction"], "rolling_friction")
    w = p["walls"]
    model = "model hertz tangential history rolling_friction cdt"

    L = []
    a = L.append
    a("# LIGGGHTS 3.8 input written by bench/liggghts_io.py")
    a("units           si")
    a("atom_style      granular")
    a("atom_modify     map array")
    a("boundary        f f f")
    a("newton          off")
    a("communicate     single vel yes")
    if int(ranks) > 1:
        a("processors      * * 1")
    a("read_data       %s" % data_file)
    a("hard_particles  yes")
    a("neighbor        %s bin" % _g(p["skin"]))
    a("neigh_modify    delay 0")
    a("pair_style      gran %s" % model)
    a("pair_coeff      * *")
    a("fix m1 all property/global youngsModulus peratomtype %s %s"
      % (_g(E[0]), _g(E[1])))
    a("fix m2 all property/global poissonsRatio peratomtype %s %s"
      % (_g(nu[0]), _g(nu[1])))
    a("fix m3 all property/global coefficientRestitution peratomtypepair %s"
      % _typepair(e_gg, e_gw))
    a("fix m4 all property/global coefficientFriction peratomtypepair %s"
      % _typepair(mu_gg, mu_gw))
    a("fix m5 all property/global coefficientRollingFriction peratomtypepair %s"
      % _typepair(mr_gg, mr_gw))
    for name, plane, key in (("wxlo", "xplane", "xlo"), ("wxhi", "xplane", "xhi"),
                             ("wylo", "yplane", "ylo"), ("wyhi", "yplane", "yhi"),
                             ("wzlo", "zplane", "zlo"), ("wzhi", "zplane", "zhi")):
        a("fix %s all wall/gran %s primitive type 2 %s %s"
          % (name, model, plane, _g(w[key])))
    a("fix grav all gravity %s vector 0 0 -1" % _g(p["gravity"]))
    a("fix integr all nve/sphere")
    a("timestep        %s" % _g(p["dt"]))

    if dump_forces is not None:
        a("")
        a("# one evaluation at the initial state; contact forces dumped at step 0")
        a("compute pgl all pair/gran/local id force force_normal delta")
        cols = " ".join("c_pgl[%d]" % k for k in range(1, len(PAIR_DUMP_COLUMNS) + 1))
        a("dump dpf all local 1 %s %s" % (dump_forces, cols))
        a('dump_modify dpf format "%s"' % " ".join(["%.16e"] * len(PAIR_DUMP_COLUMNS)))
        _thermo(a, "step atoms ke")
        a("run 0")
        a("undump dpf")
        if count_contacts:
            _contact_count_block(a, p)
        return _write_lines(path, L)

    if count_contacts:
        _contact_count_block(a, p)

    if warmup > 0:  # untimed steps first: the timed run's "Loop time" is the last one printed
        a("")
        a("# warm-up (untimed)")
        _thermo(a, "step atoms ke")
        a("thermo          %d" % warmup)
        a("run %d" % warmup)
    a("")
    a("# timed run")
    _thermo(a, "step atoms ke")
    a("thermo          %d" % max(steps, 1))
    a("run %d" % steps)
    _write_lines(path, L)


def _contact_count_block(a, p):
    a("")
    a("# contact count at the initial state (outside the timed run)")
    a("compute cn all contact/atom")
    a("compute cnr all reduce ave c_cn")
    a("variable zc equal c_cnr")
    names = ["c_cnr"]
    if p.get("near_gap") is not None:
        a("compute cnn all contact/atom skin %s" % _g(p["near_gap"]))
        a("compute cnnr all reduce ave c_cnn")
        a("variable zn equal c_cnnr")
        names.append("c_cnnr")
    _thermo(a, "step atoms %s" % " ".join(names))
    a("run 0")
    a('print "SIGRAN_MEAN_CONTACTS ${zc}"')
    if p.get("near_gap") is not None:
        a('print "SIGRAN_MEAN_NEAR_CONTACTS ${zn}"')
    _thermo(a, "step atoms")
    if p.get("near_gap") is not None:
        a("uncompute cnnr")
        a("uncompute cnn")
    a("uncompute cnr")
    a("uncompute cn")


def _thermo(a, columns):
    # thermo_style resets thermo_modify, so repeat it after each one
    a("thermo_style    custom %s" % columns)
    a("thermo_modify   norm no lost error")


def _write_lines(path, lines):
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


# ---------------------------------------------------------------------------
# running
# ---------------------------------------------------------------------------

def run_liggghts(input_path, ranks, cwd, timeout=None, extra_mpi_args=()):
    """Run ``mpirun --allow-run-as-root -np ranks liggghts -in input_path``.

    Every rank runs under ``/usr/bin/time -f "maxrss_kb %M"``.  With
    B = basename(input_path): stdout goes to ``cwd/B.stdout``, stderr (where
    time writes) to ``cwd/B.stderr``, the LIGGGHTS log to ``cwd/B.log``.

    Returns a dict:
      loop_seconds, procs, steps, atoms   from the last "Loop time of ..."
      loops                list of (seconds, procs, steps, atoms), all runs
      peak_rss_bytes       sum over ranks of each rank's peak RSS (GNU time
                           %M, KiB * 1024); None if time's lines were missing
      rss_per_rank_bytes   list, one per rank
      mpirun_tree_maxrss_bytes  ru_maxrss from os.wait4 on mpirun: the
                           largest single process of the tree, not a sum
      rss_method           text saying what was measured
      mean_contacts, mean_near_contacts  when the input printed them
      stdout, stderr, log  file paths; returncode
    Raises RuntimeError if LIGGGHTS fails or prints no loop time.
    """
    ranks = int(ranks)
    if ranks < 1:
        raise ValueError("ranks must be >= 1")
    cwd = os.path.abspath(cwd)
    input_path = os.path.abspath(input_path)
    stem = os.path.join(cwd, os.path.basename(input_path))
    out_path = stem + ".stdout"
    err_path = stem + ".stderr"
    log_path = stem + ".log"
    cmd = (["mpirun", "--allow-run-as-root", "-np", str(ranks)]
           + list(extra_mpi_args)
           + ["/usr/bin/time", "-f", "maxrss_kb %M",
              "liggghts", "-in", input_path, "-log", log_path])
    with open(out_path, "w") as fo, open(err_path, "w") as fe:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=fo, stderr=fe,
                                stdin=subprocess.DEVNULL)
        try:
            if timeout is None:
                _, status, ru = os.wait4(proc.pid, 0)
            else:
                proc.wait(timeout=timeout)   # no rusage on this path
                status, ru = None, None
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise RuntimeError("LIGGGHTS exceeded %s s; see %s"
                               % (timeout, out_path))
    if status is not None:
        rc = os.waitstatus_to_exitcode(status)
        proc.returncode = rc
    else:
        rc = proc.returncode

    with open(out_path, errors="replace") as f:
        out = f.read()
    with open(err_path, errors="replace") as f:
        err = f.read()
    loops = [(float(m.group(1)), int(m.group(2)), int(m.group(3)),
              int(m.group(4))) for m in _LOOP_RE.finditer(out)]
    if rc != 0 or not loops:
        tail = "\n".join((out + "\n" + err).strip().splitlines()[-25:])
        raise RuntimeError("LIGGGHTS failed (rc=%s, %d loop lines); tail:\n%s"
                           % (rc, len(loops), tail))
    rss = [int(m.group(1)) * 1024 for m in _RSS_RE.finditer(err)]
    res = {
        "loop_seconds": loops[-1][0],
        "procs": loops[-1][1],
        "steps": loops[-1][2],
        "atoms": loops[-1][3],
        "loops": loops,
        "rss_per_rank_bytes": rss,
        "peak_rss_bytes": sum(rss) if len(rss) == ranks else None,
        "mpirun_tree_maxrss_bytes": (ru.ru_maxrss * 1024) if ru else None,
        "rss_method": ("sum over the %d liggghts ranks of each rank's peak "
                       "resident set size (GNU /usr/bin/time %%M around each "
                       "rank); excludes mpirun/orted themselves" % ranks),
        "stdout": out_path,
        "stderr": err_path,
        "log": log_path,
        "returncode": rc,
    }
    for key, val in _MARK_RE.findall(out):
        try:
            res[key.lower()] = float(val)
        except ValueError:
            res[key.lower()] = val
    return res


# ---------------------------------------------------------------------------
# dump parsing
# ---------------------------------------------------------------------------

def read_pair_dump(path):
    """Parse the ``dump local`` written by write_input(dump_forces=...).

    Returns a list of (id_i, id_j, fn_x, fn_y, fn_z, f_x, f_y, f_z, delta):
    ids as int; f = total contact force on atom id_i; fn = its component
    along the line of centres (includes normal damping); delta = overlap
    r_i + r_j - |x_i - x_j|.  Only the first snapshot is read.
    """
    rows = []
    with open(path) as f:
        lines = f.read().splitlines()
    k = 0
    n_entries = None
    while k < len(lines):
        line = lines[k]
        if line.startswith("ITEM: NUMBER OF"):
            n_entries = int(lines[k + 1].split()[0])
            k += 2
            continue
        if line.startswith("ITEM: ENTRIES"):
            ncol = len(line.split()) - 2
            if ncol != len(PAIR_DUMP_COLUMNS):
                raise ValueError("%s: %d columns, expected %d"
                                 % (path, ncol, len(PAIR_DUMP_COLUMNS)))
            k += 1
            while k < len(lines) and not lines[k].startswith("ITEM:"):
                s = lines[k].split()
                k += 1
                if not s:
                    continue
                v = [float(c) for c in s]
                rows.append((int(round(v[0])), int(round(v[1])),
                             v[6], v[7], v[8], v[3], v[4], v[5], v[9]))
            break
        k += 1
    if n_entries is None:
        raise ValueError("%s: not a LIGGGHTS dump local file" % path)
    if len(rows) != n_entries:
        raise ValueError("%s: header says %d entries, read %d"
                         % (path, n_entries, len(rows)))
    return rows
