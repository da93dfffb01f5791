"""The one HDF5 format of a chute run: its datasets, a writer and a reader.

One file per run. Root attributes: every parameter of ``lib.physics.params.SPEC`` under its own name,
the derived values listed in :data:`DERIVED`, ``status`` ('complete' or 'failed: <reason>'),
``steady`` ('steady', 'not steady', 'stopped' for a stationary static pile, or 'unknown'),
``schema_version``.

Schema 2 (this writer) adds two groups to schema 1 (still read): ``/summary``, the flow
summary (lib.run.summary) stored once as scalar datasets with the error model as an attribute,
and ``/final``, the final configuration as arrays (grains, velocities, spins, bed, cell
height), from which ``init=`` and ramps start without any YADE scene file. Arrays are stored
gzip-compressed (lossless), so a committed result is a few hundred kB.

Datasets (n = bins, T = time-series samples), each with a ``units`` attribute:
"""
from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import tempfile

import h5py
import numpy as np

from lib.physics.cg import SUMS as CG_SUMS, CGSums
from lib.physics import errors
from lib.physics.params import SPEC
from lib.physics.profiles import Profiles
from lib.run.frames import Frames
from lib.physics.scene import Bed, Grains, Start

__all__ = ["SCHEMA_VERSION", "READABLE_VERSIONS", "SUMMARY", "FINAL", "DATASETS", "DERIVED", "TIMESERIES", "Run", "write_run", "read_run", "read_result", "read_attrs",
           "write_table", "read_table", "result_stem", "final_scene", "checkpoint_sidecar",
           "RAMP_DATASETS", "write_ramp", "read_ramp", "read_final", "FRAMES", "read_frames",
           "has_frames", "Unreadable", "opened"]

SCHEMA_VERSION = 2
#: versions :func:`read_run` reads (1: no /summary, no /final)
READABLE_VERSIONS = (1, 2)

#: path -> (shape in symbols, unit, meaning)
DATASETS = {
    "profiles/edges": ("n+1", "d_s", "bin edges in y above the bed reference (top of a nominal bed disk)"),
    "profiles/y": ("n", "d_s", "bin centres"),
    "profiles/nu": ("n", "1", "areal solid fraction"),
    "profiles/nu_s": ("n", "1", "areal solid fraction of small grains"),
    "profiles/nu_l": ("n", "1", "areal solid fraction of large grains"),
    "profiles/vx": ("n", "sqrt(g d_s)", "mean velocity along the flow: the centres' momentum over their mass on the kernel "
                    "of width profiles.attrs['cg_width'] (lib.physics.cg); results without it: mass-weighted over disk areas in the bins"),
    "profiles/sigma": ("n,2,2", "rho g d_s", "stress tensor [[xx,xy],[yx,yy]], compressive positive, on the same kernel as vx "
                       "(results without cg_width: slab averages)"),
    "profiles/sigma_kin": ("n,2,2", "rho g d_s", "kinetic part of sigma"),
    "profiles/nu_err": ("n", "1", "standard error of nu (block averaging)"),
    "profiles/nu_s_err": ("n", "1", "standard error of nu_s"),
    "profiles/nu_l_err": ("n", "1", "standard error of nu_l"),
    "profiles/vx_err": ("n", "sqrt(g d_s)", "standard error of vx"),
    "profiles/sigma_err": ("n,2,2", "rho g d_s", "standard error of sigma"),
    "profiles/blocks/nu": ("B,n", "1", "nu of each of the B averaging blocks (errors of derived values)"),
    "profiles/blocks/nu_s": ("B,n", "1", "nu_s per block"),
    "profiles/blocks/nu_l": ("B,n", "1", "nu_l per block"),
    "profiles/blocks/vx": ("B,n", "sqrt(g d_s)", "vx per block"),
    "profiles/blocks/sigma": ("B,n,2,2", "rho g d_s", "sigma per block"),
    "profiles/weight": ("n", "rho d_s", "weight of the grain centres above each bin centre, on the kernel of vx and sigma "
                        "(times g cos theta: the load P balances; lib.physics.cg). Absent in results recorded without consistent fields, "
                        "whose vx is mass-weighted over disk areas and sigma a slab average"),
    "profiles/blocks/weight": ("B,n", "rho d_s", "weight per block (with profiles/weight)"),
    "profiles/cg/edges": ("m+1", "d_s", "edges of the fine slabs of the coarse-graining sums (lib.physics.cg)"),
    "profiles/cg/mass": ("m", "rho d_s", "(1/L) sum of m_i over the centres in each slab, per frame"),
    "profiles/cg/mom": ("m,2", "rho d_s sqrt(g d_s)", "(1/L) sum of m_i v_i over the centres in each slab, per frame"),
    "profiles/cg/mvv": ("m,2,2", "rho g d_s^2", "(1/L) sum of m_i v_i v_i over the centres in each slab, per frame"),
    "profiles/cg/fl": ("m,2,2", "rho g d_s^2", "-(1/L) sum of F_c l_c times the fraction of each branch in the slab, per frame"),
    "profiles/cg/below": ("m", "rho d_s", "(1/L) sum of m_i times the share of the slab below each centre, per frame"),
    "profiles/cg/blocks/mass": ("B,m", "rho d_s", "cg/mass per averaging block"),
    "profiles/cg/blocks/mom": ("B,m,2", "rho d_s sqrt(g d_s)", "cg/mom per block"),
    "profiles/cg/blocks/mvv": ("B,m,2,2", "rho g d_s^2", "cg/mvv per block"),
    "profiles/cg/blocks/fl": ("B,m,2,2", "rho g d_s^2", "cg/fl per block"),
    "profiles/cg/blocks/below": ("B,m", "rho d_s", "cg/below per block"),
    "timeseries/t": ("T", "t0", "time of the sample"),
    "timeseries/vx_mean": ("T", "sqrt(g d_s)", "mass-weighted mean velocity of all grains along x"),
    "timeseries/ekin": ("T", "rho g d_s^3", "kinetic energy (translation + rotation) of all grains"),
    "timeseries/n_contacts": ("T", "1", "number of contacts (grain-grain and grain-bed)"),
    "timeseries/max_overlap": ("T", "d_s", "largest overlap at the sample"),
    "timeseries/mean_overlap": ("T", "d_s", "mean overlap over contacts at the sample"),
    "timeseries/h_flow": ("T", "d_s", "flow height 2 <y>_mass (exact for a uniform layer)"),
    "timeseries/y_large": ("T", "d_s", "mass centre height of the large grains (NaN if none)"),
}

#: datasets of a theta-ramp result (yade_scripts/ramp.py): one entry per window (W windows)
RAMP_DATASETS = {
    "ramp/t": ("W", "t0", "middle of the window"),
    "ramp/theta": ("W", "deg", "mean slope angle over the window"),
    "ramp/I_D": ("W", "1", "<I_D> over the central part (lib.physics.rheology.central_part; eq. 6)"),
    "ramp/I_D_err": ("W", "1", "its standard error (blocks within the window)"),
    "ramp/mu_star": ("W", "1", "<mu*> = <tau/P> over the same bins"),
    "ramp/mu_star_err": ("W", "1", "its standard error"),
    "ramp/I": ("W", "1", "<I> with d = d_s (eq. 1)"),
    "ramp/D_central": ("W", "1", "<D> over the same bins (eq. 4)"),
    "ramp/H_measured": ("W", "d_s", "measured flow height"),
    "ramp/nu_bulk": ("W", "1", "bulk solid fraction"),
    "ramp/vx_mean": ("W", "sqrt(g d_s)", "mean v_x of all grains over the window"),
}

#: the flow summary (lib.run.summary.flow_summary): name -> (unit, meaning); scalars in /summary
SUMMARY = {
    "t_from": ("t0", "start of the averaging window"),
    "t_to": ("t0", "end of the averaging window"),
    "n_samples": ("1", "samples averaged"),
    "H_measured": ("d_s", "flow height from the averaged nu profile (lib.physics.rheology.flow_height)"),
    "n_central": ("1", "bins of the central part 5 <= y <= H_measured - 5 (lib.physics.rheology.central_part)"),
    "nu_bulk": ("1", "mean nu over the central part"),
    "nu_bulk_err": ("1", "its standard error"),
    "I_D": ("1", "<I_D> over the central part (eq. 6)"),
    "I_D_err": ("1", "its standard error"),
    "I": ("1", "<I> with d = d_s over the central part (eq. 1)"),
    "I_err": ("1", "its standard error"),
    "mu_star": ("1", "<mu*> = <tau/P> over the central part"),
    "mu_star_err": ("1", "its standard error"),
    "D_central": ("1", "<D> over the central part (eq. 4)"),
    "D_central_err": ("1", "its standard error"),
    "vx_mean": ("sqrt(g d_s)", "mass-weighted mean v_x of all grains over the window"),
    "vx_mean_err": ("sqrt(g d_s)", "its standard error"),
    "vx_surface": ("sqrt(g d_s)", "v_x of the highest bin with nu >= nu_bulk/2 (free surface)"),
    "vx_surface_err": ("sqrt(g d_s)", "its standard error"),
    "vx_slip": ("sqrt(g d_s)", "v_x of the lowest bin, 0 <= y < binWidth (basal slip)"),
    "vx_slip_err": ("sqrt(g d_s)", "its standard error"),
    "y_large": ("d_s", "mass centre height of the large grains over the window (NaN if none)"),
    "y_large_err": ("d_s", "its standard error"),
    "err_factor": ("1", "correlation widening factor of the block errors (lib.physics.stats.error_factor)"),
    "tau_vx": ("t0", "correlation time of the mean-velocity record over the window"),
}

#: the final configuration (schema 2): path -> (shape, unit, meaning); N grains, n_bed bed disks
FINAL = {
    "final/pos": ("N,2", "d_s", "grain centres (x, y) at the end of the run"),
    "final/d": ("N", "d_s", "grain diameters"),
    "final/large": ("N", "1", "1 for a large grain, 0 for a small one"),
    "final/vel": ("N,2", "sqrt(g d_s)", "grain velocities (v_x, v_y)"),
    "final/omega": ("N", "1/t0", "grain angular velocities about z"),
    "final/bed_x": ("n_bed", "d_s", "bed disk centres along x (on y = -1/2), sorted"),
    "final/bed_d": ("n_bed", "d_s", "bed disk diameters (summing to L)"),
    "final/ly": ("", "d_s", "height of the periodic cell"),
}

#: frames of a run with framesEvery > 0 (lib.run.frames): F frames of N grains, float32, chunked
#: and gzip-compressed; absent without frames (analysis/movie.py, analysis/export_vtk.py)
FRAMES = {
    "frames/t": ("F", "t0", "time of each frame"),
    "frames/pos": ("F,N,2", "d_s", "grain centres (x wrapped into [0, L), y above the bed reference)"),
    "frames/vel": ("F,N,2", "sqrt(g d_s)", "grain velocities (v_x, v_y)"),
    "frames/omega": ("F,N", "1/t0", "grain spins about z"),
    "frames/radius": ("N", "d_s", "grain radii (the same in every frame)"),
    "frames/large": ("N", "1", "1 for a large grain, 0 for a small one"),
    "frames/bed_x": ("n_bed", "d_s", "bed disk centres along x (on y = -1/2)"),
    "frames/bed_d": ("n_bed", "d_s", "bed disk diameters"),
    "frames/length": ("", "d_s", "period L of the cell along x"),
}

#: ramp datasets renamed since schema 1 (one name per quantity): new path -> old path
_RAMP_RENAMED = {"ramp/mu_star": "ramp/mu", "ramp/mu_star_err": "ramp/mu_err",
                 "ramp/D_central": "ramp/D", "ramp/H_measured": "ramp/H"}

TIMESERIES = tuple(k.split("/")[1] for k in DATASETS if k.startswith("timeseries/"))
_PROFILE_FIELDS = tuple(f.name for f in dataclasses.fields(Profiles)
                        if f.name not in ("blocks", "err_factor", "tau_vx", "cg", "cg_width"))
#: profile datasets a result may lack (recorded without the consistent coarse-graining)
_OPTIONAL = ("profiles/weight", "profiles/blocks/weight")

#: derived root attributes: name -> (unit, meaning)
DERIVED = {
    "dt": ("t0", "time step"),
    "t_steady": ("t0", "start of the steady state found by lib.physics.steady (detectSteady=1), else NaN"),
    "t_avg_from": ("t0", "start of the averaging window of the profiles"),
    "precision_reached": ("", "1 if the run stopped because <I_D> reached `precision` (detectSteady=1)"),
    "vx_drift": ("", "relative change of mean v_x between the halves of the averaging window"),
    "t_c": ("t0", "small-small contact duration (continuous time, calibrated cn)"),
    "kn_contact": ("rho g d_s", "contact normal stiffness"),
    "ks_contact": ("rho g d_s", "contact tangential stiffness"),
    "cn": ("rho sqrt(g) d_s^1.5", "calibrated normal damping of every contact"),
    "cn_paper": ("rho sqrt(g) d_s^1.5", "the paper's zeta(e), which ignores the force cut-off"),
    "N_s": ("1", "number of small grains"),
    "N_l": ("1", "number of large grains"),
    "N_bed": ("1", "number of bed disks"),
    "nu_deposit": ("1", "solid fraction of the initial deposit"),
    "init_theta": ("deg", "slope of the init= result the run started from (absent without init): "
                   "the same slope marks a continuation (lib.study.catalogue.is_continuation)"),
    "deposit_theta": ("deg", "slope of the run from a deposit that the chain of init= runs began "
                      "with (absent without init; lib.run.runfiles.deposit_theta)"),
    "H_measured": ("d_s", "flow height from the averaged nu profile (lib.physics.rheology.flow_height)"),
    "nu_bulk": ("1", "mean nu over the central half of the layer"),
    "overlap_max": ("d_s", "largest overlap seen at any sample"),
    "overlap_mean": ("d_s", "mean over samples of the mean contact overlap"),
    "overlap_max_avg": ("d_s", "largest overlap seen in the averaging window"),
    "rigid_limit": ("", "'ok', or 'exceeded: ...' when the mean overlap passed overlapWarn while averaging"),
    "t_reached": ("t0", "simulated time reached"),
    "steps": ("1", "time steps done"),
    "wall_time": ("s", "wall-clock time of the run (from its first start, if resumed)"),
    "particle_steps_per_s": ("1/s", "grains times steps per wall second since the run's last start"),
    "yade_version": ("", "YADE version"),
    "git_commit": ("", "commit of this package that ran"),
    "e_measured": ("", "JSON: pair kind -> [mean, std, min, max] restitution over entry phases"),
}


@dataclasses.dataclass
class Run:
    """One run: ``attrs`` (parameters, derived values, status), ``profiles`` (or None when no
    sample was averaged), ``timeseries`` (dict of TIMESERIES name -> (T,) array), ``summary`` (the flow summary, or
    None) and ``final`` (a lib.physics.scene.Start of the final configuration, or None)."""

    attrs: dict
    profiles: Profiles | None
    timeseries: dict
    summary: dict | None = None     # SUMMARY name -> value (lib.run.summary), None in schema 1
    final: Start | None = None      # the final configuration, None in schema 1 or if failed
    frames: Frames | None = None    # written when given; read_run leaves it None (read_frames)


@contextlib.contextmanager
def _atomic_h5(path, overwrite):
    """Yield an open h5py.File; on success its bytes go to a temporary file next to ``path``,
    which is then moved onto ``path`` with os.replace; on any error the temporary is removed.
    Refuses an existing ``path`` unless ``overwrite``, so that no result is ever silently
    replaced.

    The HDF5 file is built in memory and written out with plain writes: a write error (a full
    disk, the file size limit of ``ulimit -f``, a quota, an I/O error) is then an OSError with
    its errno, where HDF5 meeting it while writing may crash the process instead."""
    path = os.fspath(path)
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path} exists; pass overwrite=1 to replace it")
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".h5", dir=directory)
    os.close(fd)
    try:
        buf = io.BytesIO()
        with h5py.File(buf, "w") as f:
            f.attrs["schema_version"] = SCHEMA_VERSION
            yield f
        with open(tmp, "wb") as out:
            out.write(buf.getbuffer())
            out.flush()
            os.fsync(out.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)       # mkstemp makes 0600; a result is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


class Unreadable(ValueError):
    """The HDF5 file ``path`` cannot be read as this module's readers need it: ``reason`` says
    what is wrong in one line (a damaged file, a dataset missing, an unknown schema). Every
    reader of this module raises it for any failure of h5py or HDF5 inside the file, which
    may otherwise be an OSError, a RuntimeError or a KeyError with a long traceback."""

    def __init__(self, path, reason):
        super().__init__(f"{os.fspath(path)}: {reason}")
        self.path, self.reason = os.fspath(path), reason


@contextlib.contextmanager
def opened(path):
    """The HDF5 file ``path`` open for reading; what goes wrong reading it inside the block is
    raised as :class:`Unreadable` (a missing file too: 'no such file')."""
    if not os.path.exists(path):
        raise Unreadable(path, "no such file")
    try:
        with h5py.File(path, "r") as f:
            yield f
    except Unreadable:
        raise
    except KeyError as err:             # h5py's KeyError for a link it cannot follow, too
        text = _first_line(err).strip("'\"")
        raise Unreadable(path, f"damaged or incomplete HDF5 file ({text})") from None
    except Exception as err:            # OSError, RuntimeError, ValueError ... from HDF5
        raise Unreadable(path, f"damaged HDF5 file ({_first_line(err)})") from None


def _first_line(err):
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def result_stem(path):
    """<stem> of a result path <stem>.h5 (the path itself if it does not end in .h5): the name
    its side files (final scene, checkpoint) are built on."""
    path = os.fspath(path)
    return path[:-3] if path.endswith(".h5") else path


def final_scene(path):
    """The final YADE scene kept next to a run result: <stem>.final.yade.gz for <stem>.h5."""
    return result_stem(path) + ".final.yade.gz"


def checkpoint_sidecar(path):
    """The checkpoint's sidecar of an unfinished run: <stem>.ckpt.npz for <stem>.h5 (it names
    the checkpointed scene; yade_scripts/chute.py Checkpoint writes both)."""
    return result_stem(path) + ".ckpt.npz"


def checkpoint_time(path):
    """t (t0) reached by the checkpoint of the unfinished run whose result is ``path`` (the
    last time-series sample of its sidecar), None if it has no readable checkpoint."""
    try:
        with np.load(checkpoint_sidecar(path)) as z:
            return float(z["ts_t"][-1])
    except (OSError, KeyError, ValueError, IndexError):
        return None


def write_run(path, run: Run, overwrite=False):
    """Write ``run`` atomically: to a temporary file in the same directory, then os.replace.

    Refuses (FileExistsError) to replace an existing file unless ``overwrite``.
    """
    missing = [s.name for s in SPEC if s.name not in run.attrs]
    if missing:
        raise ValueError(f"run attributes lack parameters {missing}")
    for key in ("status", "steady"):
        if key not in run.attrs:
            raise ValueError(f"run attributes lack {key!r}")
    with _atomic_h5(path, overwrite) as f:
        for k, v in run.attrs.items():
            if k != "schema_version":           # the file is in this writer's schema
                f.attrs[k] = v
        t_len = None
        for name in TIMESERIES:
            a = np.asarray(run.timeseries[name], float)
            if a.ndim != 1 or (t_len is not None and len(a) != t_len):
                raise ValueError(f"timeseries/{name} must be 1-D of one common length")
            t_len = len(a)
            _dataset(f, f"timeseries/{name}", a)
        if run.profiles is not None:
            pr = run.profiles
            n = len(pr.y)
            n_b = len(pr.blocks["nu"]) if pr.blocks is not None else 0
            m = len(pr.cg.edges) - 1 if pr.cg is not None else 0
            for path_, (shape, _, _) in DATASETS.items():
                if not path_.startswith("profiles/"):
                    continue
                a = _profile_array(pr, path_)
                if a is None:               # no blocks, or recorded without consistent fields
                    if path_.startswith(("profiles/blocks/", "profiles/cg/")) or path_ in _OPTIONAL:
                        continue
                    raise ValueError(f"{path_} is missing")
                want = tuple({"n+1": n + 1, "n": n, "B": n_b, "m": m, "m+1": m + 1}.get(s)
                             or int(s) for s in shape.split(","))
                if a.shape != want:
                    raise ValueError(f"{path_} has shape {a.shape}, schema says {want}")
                _dataset(f, path_, a)
            g = f["profiles"]
            if pr.cg is not None:
                g.attrs["cg_width"] = pr.cg_width
            g.attrs["n_samples"] = pr.n_samples
            g.attrs["t_first"] = pr.t_first
            g.attrs["t_last"] = pr.t_last
        if run.summary is not None:
            missing = sorted(set(SUMMARY) - set(run.summary))
            if missing:
                raise ValueError(f"summary lacks {missing}")
            g = f.create_group("summary")
            g.attrs["error_model"] = str(run.summary.get("error_model", ""))
            for name, (unit, meaning) in SUMMARY.items():
                ds = g.create_dataset(name, data=float(run.summary[name]))
                ds.attrs["units"], ds.attrs["meaning"] = unit, meaning
        if run.final is not None:
            _write_final(f, run.final)
        if run.frames is not None:
            _write_frames(f, run.frames)


def _profile_array(pr, path):
    """The array of ``pr`` (Profiles) that the dataset ``path`` holds, or None if it has none."""
    parts = path.split("/")[1:]
    if parts[0] == "cg":
        if pr.cg is None:
            return None
        if parts[1] == "blocks":
            return None if pr.cg.blocks is None else np.asarray(pr.cg.blocks[parts[2]], float)
        return np.asarray(getattr(pr.cg, parts[1]), float)
    if parts[0] == "blocks":
        if pr.blocks is None or parts[1] not in pr.blocks:
            return None
        return np.asarray(pr.blocks[parts[1]], float)
    a = getattr(pr, parts[0])
    return None if a is None else np.asarray(a, float)


def _read_cg(g):
    """lib.physics.cg.CGSums of a result's ``profiles/cg`` group."""
    blocks = {k: g["blocks"][k][()] for k in g["blocks"]} if "blocks" in g else None
    return CGSums(**{k: g[k][()] for k in ("edges",) + tuple(CG_SUMS)}, blocks=blocks)


def _write_final(f, start: Start):
    gr = start.grains
    arrays = {"final/pos": gr.pos, "final/d": gr.d, "final/large": np.asarray(gr.large, np.int8),
              "final/vel": start.vel, "final/omega": start.omega, "final/bed_x": start.bed.x,
              "final/bed_d": start.bed.d, "final/ly": float(start.ly)}
    n, n_bed = len(gr.d), len(start.bed.d)
    for key, (shape, unit, meaning) in FINAL.items():
        a = np.asarray(arrays[key])
        want = tuple({"N": n, "n_bed": n_bed}.get(s) or int(s) for s in shape.split(",") if s)
        if a.shape != want:
            raise ValueError(f"{key} has shape {a.shape}, schema says {want}")
        ds = f.create_dataset(key, data=a, **_packed(a))
        ds.attrs["units"], ds.attrs["meaning"] = unit, meaning


def _write_frames(f, fr: Frames):
    """/frames: per-frame arrays as float32 in chunks of whole frames (about 256 kB each, so a
    reader of one frame decompresses few others), gzip with byte shuffling."""
    arrays = {"frames/t": np.asarray(fr.t, float), "frames/pos": fr.pos, "frames/vel": fr.vel,
              "frames/omega": fr.omega, "frames/radius": fr.radius,
              "frames/large": np.asarray(fr.large, np.int8), "frames/bed_x": fr.bed_x,
              "frames/bed_d": fr.bed_d, "frames/length": float(fr.length)}
    n_f, n = fr.n_frames, len(fr.radius)
    for key, (shape, unit, meaning) in FRAMES.items():
        a = np.asarray(arrays[key])
        if key in ("frames/pos", "frames/vel", "frames/omega", "frames/radius"):
            a = a.astype(np.float32)
        want = tuple({"F": n_f, "N": n, "n_bed": len(fr.bed_x)}.get(s) or int(s)
                     for s in shape.split(",") if s)
        if a.shape != want:
            raise ValueError(f"{key} has shape {a.shape}, schema says {want}")
        kw = _packed(a)
        if a.ndim >= 2 and n_f:
            per_frame = max(a[0].nbytes, 1)
            kw = dict(compression="gzip", compression_opts=6, shuffle=True,
                      chunks=(int(min(n_f, max(1, (256 << 10) // per_frame))),) + a.shape[1:])
        ds = f.create_dataset(key, data=a, **kw)
        ds.attrs["units"], ds.attrs["meaning"] = unit, meaning


def has_frames(path) -> bool:
    """Whether the chute result ``path`` holds frames (/frames)."""
    with opened(path) as f:
        return "frames" in f


def read_frames(path, every=1) -> Frames | None:
    """The frames stored in a chute result (every ``every``-th one), or None if it has none."""
    with opened(path) as f:
        if "frames" not in f:
            return None
        g = f["frames"]
        pick = slice(None, None, int(every))
        return Frames(t=g["t"][pick], pos=g["pos"][pick], vel=g["vel"][pick],
                      omega=g["omega"][pick], radius=g["radius"][()],
                      large=g["large"][()].astype(bool), length=float(g["length"][()]),
                      bed_x=g["bed_x"][()], bed_d=g["bed_d"][()])


def _packed(a):
    """Lossless compression for arrays worth it (h5py's gzip with byte shuffling)."""
    return dict(compression="gzip", compression_opts=6, shuffle=True) if np.size(a) > 64 else {}


def _dataset(f, path, a):
    ds = f.create_dataset(path, data=a, **_packed(a))
    ds.attrs["units"] = DATASETS[path][1]
    ds.attrs["meaning"] = DATASETS[path][2]


def _root_attrs(f, path) -> dict:
    version = int(f.attrs.get("schema_version", -1))
    if version not in READABLE_VERSIONS:
        raise Unreadable(path, f"schema_version {version}, this reader knows "
                               f"{READABLE_VERSIONS}")
    return {k: _plain(v) for k, v in f.attrs.items()}


def read_attrs(path) -> dict:
    """The root attributes of a file written by :func:`write_run`, nothing else read: what
    a run's state needs (lib.study.results.state) without its profiles and their widening."""
    with opened(path) as f:
        return _root_attrs(f, path)


def read_run(path, widen=True) -> Run:
    """Read a file written by :func:`write_run`; profile errors are widened for the flow's
    correlation (lib.physics.errors.widen: ``profiles.err_factor``, ``profiles.tau_vx``)
    unless ``widen`` is False (the plain block errors as stored, to write them back)."""
    with opened(path) as f:
        return _run_of(f, path, widen)


def read_result(path, widen=True):
    """(kind, what it holds) of a result file, read in one opening: ('run', :class:`Run`) as
    :func:`read_run` gives it, ('ramp', (attrs, data)) as :func:`read_ramp`, or (None, None)
    for an HDF5 file of another kind (a campaign table, a foreign file); raises
    :class:`Unreadable`."""
    with opened(path) as f:
        kind = f.attrs.get("kind", None)
        kind = kind.decode() if isinstance(kind, bytes) else kind
        if kind == "theta ramp":
            return "ramp", _ramp_of(f, path)
        if kind != "campaign table" and "schema_version" in f.attrs and "timeseries" in f:
            return "run", _run_of(f, path, widen)
        return None, None


def _run_of(f, path, widen):
    """The :class:`Run` of the open result ``f`` (read_run)."""
    attrs = _root_attrs(f, path)
    ts = {name: f[f"timeseries/{name}"][()] for name in TIMESERIES}
    summary = None
    if "summary" in f:
        summary = {name: _plain(f["summary"][name][()]) for name in SUMMARY}
        summary["error_model"] = _plain(f["summary"].attrs.get("error_model", ""))
    final = _read_final(f) if "final" in f else None
    profiles = None
    if "profiles" in f:
        g = f["profiles"]
        kw = {name: g[name][()] for name in _PROFILE_FIELDS if name in g}
        if "blocks" in g:
            kw["blocks"] = {name: g["blocks"][name][()] for name in g["blocks"]}
        if "cg" in g:
            kw.update(cg=_read_cg(g["cg"]), cg_width=float(g.attrs["cg_width"]))
        kw.update(n_samples=int(g.attrs["n_samples"]), t_first=float(g.attrs["t_first"]),
                  t_last=float(g.attrs["t_last"]))
        # stored errors are plain block errors; what is read carries the correlation factor
        profiles = Profiles(**kw)
        if widen:
            profiles = errors.widen(profiles, ts)
    return Run(attrs=attrs, profiles=profiles, timeseries=ts, summary=summary, final=final)


def _read_final(f) -> Start:
    a = {key.split("/")[1]: f[key][()] for key in FINAL}
    return Start(grains=Grains(d=a["d"], large=a["large"].astype(bool), pos=a["pos"]),
                 vel=a["vel"], omega=a["omega"], bed=Bed(x=a["bed_x"], d=a["bed_d"]),
                 ly=float(a["ly"]))


def read_final(path) -> Start | None:
    """The final configuration stored in a chute result (schema 2), or None if it has none."""
    with opened(path) as f:
        return _read_final(f) if "final" in f else None


def write_ramp(path, attrs, points, overwrite=False):
    """A theta-ramp result: root ``attrs`` (the source run's parameters, the ramp's as
    ``ramp_<name>``, ``status``) and ``points`` {name: (W,) array} of RAMP_DATASETS."""
    with _atomic_h5(path, overwrite) as f:
        f.attrs["kind"] = "theta ramp"
        for k, v in attrs.items():
            f.attrs[k] = v
        n = None
        for key, (_, unit, meaning) in RAMP_DATASETS.items():
            a = np.asarray(points[key.split("/")[1]], float)
            if a.ndim != 1 or (n is not None and len(a) != n):
                raise ValueError(f"{key} must be 1-D of one common length")
            n = len(a)
            ds = f.create_dataset(key, data=a)
            ds.attrs["units"] = unit
            ds.attrs["meaning"] = meaning


def read_ramp(path):
    """(attrs, {name: (W,) array}) of a file written by :func:`write_ramp`."""
    with opened(path) as f:
        if f.attrs.get("kind") != "theta ramp":
            raise Unreadable(path, "not a theta-ramp result")
        return _ramp_of(f, path)


def _ramp_of(f, path):
    """(attrs, data) of the open theta-ramp result ``f`` (read_ramp)."""
    attrs = {k: _plain(v) for k, v in f.attrs.items()}
    stored = {k: (k if k in f else _RAMP_RENAMED.get(k, k)) for k in RAMP_DATASETS}
    return attrs, {k.split("/")[1]: f[stored[k]][()] for k in RAMP_DATASETS}


def write_table(path, rows, units, overwrite=True):
    """A campaign's summary table: group /table with one dataset per column (``units`` maps
    column -> unit, in order), numbers as float64 and text as UTF-8; atomic like write_run."""
    with _atomic_h5(path, overwrite) as f:
        f.attrs["kind"] = "campaign table"
        g = f.create_group("table")
        for col, unit in units.items():
            vals = [r.get(col) for r in rows]
            if all(isinstance(v, (int, float, np.number)) or v is None for v in vals):
                ds = g.create_dataset(col, data=np.array([np.nan if v is None else v
                                                          for v in vals], float))
            else:
                ds = g.create_dataset(col, data=[str(v) for v in vals],
                                      dtype=h5py.string_dtype())
            ds.attrs["units"] = unit
        g.attrs["columns"] = list(units)


def read_table(path):
    """{column: array} of a file written by :func:`write_table`, in column order."""
    with opened(path) as f:
        g = f["table"]
        out = {}
        for col in g.attrs["columns"]:
            a = g[col][()]
            out[col] = np.array([x.decode() if isinstance(x, bytes) else x for x in a]) \
                if a.dtype.kind in "OS" else a
        return out


def _plain(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


__doc__ += "\n".join(f"    /{k}  ({s}) [{u}]  {m}" for k, (s, u, m) in DATASETS.items())
__doc__ += "\n\nSchema 2 adds the flow summary (scalars) and the final configuration:\n"
__doc__ += "\n".join(f"    /summary/{k}  [{u}]  {m}" for k, (u, m) in SUMMARY.items())
__doc__ += "\n" + "\n".join(f"    /{k}  ({s}) [{u}]  {m}" for k, (s, u, m) in FINAL.items())
__doc__ += "\n\nA run with framesEvery > 0 holds its frames (float32, chunked, compressed):\n"
__doc__ += "\n".join(f"    /{k}  ({s}) [{u}]  {m}" for k, (s, u, m) in FRAMES.items())
__doc__ += "\n\nA theta-ramp file (root attribute kind = 'theta ramp') holds instead:\n"
__doc__ += "\n".join(f"    /{k}  ({s}) [{u}]  {m}" for k, (s, u, m) in RAMP_DATASETS.items())
