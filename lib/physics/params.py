"""The one definition of a chute run's parameters.

Every parameter of ``yade_scripts/chute.py`` is declared once in :data:`SPEC` with its default,
unit, allowed range and meaning. The command line (``NAME=VALUE``), yade-batch tables (columns of
the same names), the HDF5 root attributes and the README's parameter table are all built from it.

>>> p = validate(dict(defaults(), theta=22))
>>> p["theta"]
22.0
>>> validate(dict(defaults(), theta=60))
Traceback (most recent call last):
...
lib.physics.params.ParamError: theta=60.0 is outside (0, 45) deg (slope angle of the incline)
"""
from __future__ import annotations

import dataclasses
import math
import os


__all__ = ["Param", "SPEC", "ParamError", "defaults", "parse_cli", "validate", "markdown_table",
           "default_out", "mixture_name", "check_init", "main_job_start", "GRAIN_DEFINING", "RAMP_SPEC",
           "validate_ramp", "ramp_defaults", "THETA0", "RAMP_RATE", "RAMP_TO", "ROLES", "check_every", "same_result_path", "differing_params"]


class ParamError(ValueError):
    """A parameter is unknown, of the wrong type, or out of range."""


#: deg, the reference slope: the campaign's profile runs, and the start of every friction law
#: (lib.study.frictionmethods: method c's law runs go up from its steady state)
THETA0 = 17.0

#: deg/t0, deg: the study's theta ramp (the paper's Fig. 3b method) from THETA0 up to RAMP_TO at
#: RAMP_RATE, the defaults of yade_scripts/ramp.py (RAMP_SPEC) and of every command that plans
#: one (campaigns/ramps, estimate --ramps, run --with-ramps), and friction-law method a's rate
#: (lib.study.frictionmethods.RATE_SLOW). A faster ramp lags behind its slope by about
#: rate x 150 t0 (0.75 deg at 0.005 deg/t0 on the H = 30 layer); at 0.001 deg/t0 the ramp
#: agrees with the steady runs at 20-22 deg within 1.6 sigma (docs/method.md, theta ramps).
RAMP_RATE = 0.001
RAMP_TO = 23.0

#: role -> what a result of that role is: the vocabulary of the ``role`` parameter, which a
#: planner gives each job (lib.study.catalogue reads it back, or infers it for older results)
ROLES = {
    "profile": "a mixture's run from a deposit: its row of the study (the campaign's seed)",
    "replica": "a run from a deposit like a profile run, with another seed",
    "continued": "a profile run continued at its slope from its final state",
    "law": "a friction-law point: a run up from the mixture's start state (or from its deposit)",
    "below": "a friction-law run under the start slope, from the start state",
    "law-continued": "a law or below run continued at its slope",
    "extension": "a steady result averaged longer at its slope (detectSteady=0)",
    "ramp": "a theta ramp from a steady state",
    "stopping": "a step of a staircase down from a steady flow: does the layer stop? (lib.study.stopping)",
}


@dataclasses.dataclass(frozen=True)
class Param:
    """One parameter: ``lo``/``hi`` bound the value; ``lo_open``/``hi_open`` exclude the bound."""

    name: str
    default: object
    unit: str
    lo: float | None
    hi: float | None
    doc: str
    kind: type = float
    lo_open: bool = False
    hi_open: bool = False

    def range_text(self) -> str:
        if self.kind is str:
            return "any path"
        if self.kind is bool:
            return "{0, 1}"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{'(' if self.lo_open else '['}{lo}, {hi}{')' if self.hi_open or self.hi is None else ']'}"

    def check(self, value):
        """Return ``value`` converted to this parameter's kind, or raise :class:`ParamError`."""
        where = f"({self.doc})"
        if self.kind is str:
            if not isinstance(value, str):
                raise ParamError(f"{self.name}={value!r} must be a string {where}")
            return value
        if isinstance(value, str):
            value = _parse_number(self.name, value)
        if isinstance(value, bool):
            value = int(value)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParamError(f"{self.name}={value!r} is not a finite number {where}")
        if self.kind is bool:
            if value not in (0, 1):
                raise ParamError(f"{self.name}={value!r} must be 0 or 1 {where}")
            return int(value)
        if self.kind is int:
            if int(value) != value:
                raise ParamError(f"{self.name}={value!r} must be an integer {where}")
            value = int(value)
        else:
            value = float(value)
        low_bad = self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo))
        high_bad = self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi))
        if low_bad or high_bad:
            unit = "" if self.unit == "1" else f" {self.unit}"
            raise ParamError(f"{self.name}={value!r} is outside {self.range_text()}{unit} {where}")
        return value


# Units: d_s (small-grain mean diameter), t0 = sqrt(d_s/g), rho g d_s (2D stress), 1 = dimensionless.
SPEC: tuple[Param, ...] = (
    # --- the mixture and the chute (paper, section 2)
    Param("Dr", 3.0, "1", 1.0, 10.0, "size ratio d_l/d_s"),
    Param("Sr", 0.5, "1", 0.0, 1.0, "areal fraction of large grains n_l d_l^2/(n_l d_l^2 + n_s d_s^2)",
          hi_open=True),
    Param("theta", THETA0, "deg", 0.0, 45.0, "slope angle of the incline", lo_open=True, hi_open=True),
    Param("H", 30.0, "d_s", 5.0, 100.0, "target flowing height (sets the grain counts at nu = 0.8)"),
    Param("L", 50.0, "d_s", 10.0, 1000.0, "periodic length of the cell along the flow"),
    Param("poly", 0.2, "1", 0.0, 0.5, "polydispersity: d = d_mean * U[1-poly, 1+poly]", hi_open=True),
    # --- contact law (paper, section 2)
    Param("mu", 0.4, "1", 0.0, 2.0, "Coulomb friction coefficient between grains (and with the bed)"),
    Param("e", 0.1, "1", 0.0, 1.0, "restitution of a small-small head-on collision (calibrated)",
          lo_open=True, hi_open=True),
    Param("ktkn", 0.5, "1", 0.0, 1.0, "tangential to normal stiffness ratio k_t/k_n", lo_open=True),
    Param("kn", 1e5, "rho g d_s", 1e2, 1e9, "normal contact stiffness (2D, force per overlap)"),
    # below 1e-3 the step error is long negligible, and the calibration, which follows each
    # collision step by step (lib.physics.contact), takes ever longer and then gives up
    Param("dtFrac", 0.1, "1", 1e-3, 0.3, "time step as a fraction of the small-small contact time t_c"),
    Param("seed", 1, "1", 0, 2**31 - 1, "seed of the numpy Generator that builds the scene", kind=int),
    # --- run length and measurement
    Param("tEnd", 3000.0, "t0", 0.0, None, "total simulated time (cap)", lo_open=True),
    Param("tAvg", 100.0, "t0", 0.0, None, "averaging time: the run's last tAvg (detectSteady=0), or the least averaging "
          "after the steady state is found (detectSteady=1)",
          lo_open=True),
    Param("detectSteady", 1, "1", None, None, "1: detect the steady state, average from it, stop at `precision` "
          "(tAvg is then the least averaging time; tEnd the cap)", kind=bool),
    Param("steadyWindow", 200.0, "t0", 0.0, None, "steady when no trend over 3 such windows (detectSteady=1)",
          lo_open=True),
    Param("steadyTol", 0.01, "1", 0.0, 1.0, "largest relative drift over 3 windows called steady",
          lo_open=True),
    Param("precision", 0.02, "1", 0.0, 1.0, "target relative standard error of <I_D> (detectSteady=1)",
          lo_open=True),
    Param("sampleEvery", 0.5, "t0", 0.0, None, "period of profile and time-series samples", lo_open=True),
    Param("nBlocks", 10, "1", 2, 1000, "blocks for standard errors of time averages", kind=int),
    Param("binWidth", 1.0, "d_s", 0.05, 10.0, "width of the profile bins along y"),
    Param("nuInit", 0.5, "1", 0.05, 0.6, "solid fraction of the initial random deposit"),
    Param("layered", 0, "1", None, None, "1: the initial deposit is fully segregated (small grains below, large "
          "above) instead of a random mix, to shorten the segregation transient", kind=bool),
    Param("graded", 0, "1", None, None, "1: the initial deposit is graded (the large grains' share of "
          "the area rises linearly with height, lib.physics.scene.graded_fraction) instead of a random mix, "
          "to start near the segregated state", kind=bool),
    Param("init", "", "path", None, None, "start from this complete chute result's final state (same "
          "grains: Dr, Sr, H, L, poly, seed) instead of a random deposit; t restarts at 0", kind=str),
    Param("perturb", 0, "1", 0, 2**31 - 1, "with init=: 0 starts from the state as it is; k > 0 from a "
          "copy whose velocities and spins are multiplied by 1 + 1e-6 xi (xi standard normal, the "
          "Generator seeded k; lib.physics.scene.perturbed): copies of one state that decorrelate, "
          "replicas side by side", kind=int),
    Param("verletDist", 0.1, "d_s", 0.0, 2.0, "collider sweep distance (bounding-box enlargement)"),
    Param("overlapWarn", 1e-3, "d_s", 0.0, 1.0, "warn when the mean overlap while averaging exceeds this (paper's rigid limit: deformation < 1e-3)",
          lo_open=True),
    Param("overlapMax", 0.05, "d_s", 0.0, 1.0, "stop the run as numerically broken beyond this overlap "
          "(of a contact between small grains; times the smaller diameter of a pair of larger bodies)",
          lo_open=True),
    # --- bookkeeping
    Param("out", "", "path", None, None, "HDF5 result path (default runs/chute-<tags>.h5)", kind=str),
    Param("ckptEvery", 600.0, "s (wall)", 0.0, None, "wall-clock interval between checkpoints",
          lo_open=True),
    Param("progressEvery", 0.02, "1", 0.0, 1.0, "progress line every this fraction of tEnd",
          lo_open=True),
    Param("resume", 0, "1", None, None, "1: continue from the checkpoint next to `out`", kind=bool),
    Param("timing", 0, "1", None, None, "1: time every engine (O.timingEnabled) and print the table",
          kind=bool),
    Param("overwrite", 0, "1", None, None, "1: replace an existing result file", kind=bool),
    Param("saveScene", 0, "1", None, None, "1: also keep the final YADE scene <out stem>.final.yade.gz "
          "(yade_scripts/inspect_scene.py); init= and ramps start from the result's /final", kind=bool),
    Param("framesEvery", 0.0, "t0", 0.0, None, "0: no frames; else store the grains' positions, "
          "velocities and spins this often in the result (/frames; a multiple of sampleEvery; "
          "analysis/movie.py, analysis/export_vtk.py)"),
    Param("role", "", "text", None, None, "what the result is for the study, given by the job's "
          "planner (one of lib.physics.params.ROLES; empty: inferred from its start, "
          "lib.study.catalogue.role_of)", kind=str),
)

#: Parameters of a theta-ramp run (yade_scripts/ramp.py), which continues a chute run's final
#: state: the mixture and contact parameters are the source run's.
RAMP_SPEC: tuple[Param, ...] = (
    Param("source", "", "path", None, None, "complete chute result (.h5) whose final configuration (/final; schema 1: its .final.yade.gz) is the start",
          kind=str),
    Param("rate", RAMP_RATE, "deg/t0", -1.0, 1.0, "d theta / dt of the ramp (sign sets the direction)"),
    Param("thetaEnd", RAMP_TO, "deg", 0.0, 45.0, "slope angle at which the ramp stops", lo_open=True,
          hi_open=True),
    Param("window", 20.0, "t0", 0.0, None, "averaging window of one (I_D, mu*) point", lo_open=True),
    Param("nBlocks", 4, "1", 2, 100, "blocks per window for the point's errors", kind=int),
    Param("sampleEvery", 0.2, "t0", 0.0, None, "sampling period inside a window", lo_open=True),
    Param("updateEvery", 50, "steps", 1, 100000, "steps between updates of gravity", kind=int),
    Param("out", "", "path", None, None, "result path (default: <source>-ramp-<rate>.h5)", kind=str),
    Param("overwrite", 0, "1", None, None, "1: replace an existing result file", kind=bool),
)

_BY_NAME = {p.name: p for p in SPEC}

#: Solid fraction of the steady flowing layer used to turn H into grain counts (paper: nu ~ 0.8).
NU_FLOW = 0.8


def defaults(overrides: dict | None = None) -> dict:
    """All parameters at their defaults, updated by ``overrides`` (names are not checked here)."""
    d = {p.name: p.default for p in SPEC}
    d.update(overrides or {})
    return d


def _parse_number(name, text):
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        doc = _BY_NAME[name].doc if name in _BY_NAME else "a number"
        raise ParamError(f"{name}={text!r} is not a number ({doc})") from None


def _checked(values, spec):
    """Every parameter of ``spec`` checked (default where not given); unknown names refused."""
    names = [s.name for s in spec]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ParamError(f"unknown parameter(s) {', '.join(unknown)}; known: {', '.join(names)}")
    return {s.name: s.check(values.get(s.name, s.default)) for s in spec}


def ramp_defaults(overrides: dict | None = None) -> dict:
    """Every :data:`RAMP_SPEC` parameter at its default, updated by ``overrides``."""
    d = {p.name: p.default for p in RAMP_SPEC}
    d.update(overrides or {})
    return d


def validate_ramp(values: dict) -> dict:
    """Like :func:`validate` for :data:`RAMP_SPEC`."""
    p = _checked(values, RAMP_SPEC)
    if not p["source"]:
        raise ParamError("source= is required (a complete chute result .h5)")
    if p["rate"] == 0:
        raise ParamError("rate=0 is not a ramp; use chute.py for a steady run")
    if p["window"] / p["sampleEvery"] < 2 * p["nBlocks"]:
        raise ParamError(f"window/sampleEvery={p['window'] / p['sampleEvery']:g} must be at least "
                         f"2*nBlocks={2 * p['nBlocks']}")
    return p


def main_job_start(given: dict) -> list:
    """Start arguments the main job (``run_main``) adds to the user's ``given`` ones:
    ``["graded=1"]`` (a graded deposit: steady 2.4x sooner than the random one for the default
    mixture, same <I_D>; docs/study.md) unless ``given`` chooses a start itself (graded,
    layered or init) or has no large grains (Sr = 0)."""
    if {"graded", "layered", "init"} & set(given) or defaults(given)["Sr"] == 0:
        return []
    return ["graded=1"]


def parse_cli(argv, spec=SPEC) -> dict:
    """``["theta=22", "out=a.h5"]`` -> ``{"theta": 22, "out": "a.h5"}``; unknown names are kept
    so that :func:`validate` reports them together with the known ones. A name given twice
    (``theta=20 theta=25``) is refused."""
    over, given = {}, {}
    for arg in argv:
        if "=" not in arg:
            raise ParamError(f"argument {arg!r} is not of the form NAME=VALUE; known names: "
                             + ", ".join(_BY_NAME))
        name, text = arg.split("=", 1)
        name = name.strip()
        if name in given:           # the last one would win without a word
            raise ParamError(f"{name} is given twice ({given[name]}, {arg}): give it once")
        given[name] = arg
        known = {s.name: s for s in spec}.get(name)
        over[name] = text if known is None or known.kind is str else _parse_number(name, text)
    return over


def validate(values: dict) -> dict:
    """Check every value and the relations between them; return a new dict of clean values.

    Raises :class:`ParamError` naming the parameter, its allowed range and the value given.
    """
    p = _checked(values, SPEC)
    if p["role"] and p["role"] not in ROLES:
        raise ParamError(f"role={p['role']!r} is not a role; known: {', '.join(ROLES)} "
                         f"(or empty: inferred from the run's start)")
    if p["tAvg"] > p["tEnd"]:
        raise ParamError(f"tAvg={p['tAvg']} must not exceed tEnd={p['tEnd']} (averaging window)")
    n_avg = int(p["tAvg"] / p["sampleEvery"] + 1e-9)
    if n_avg < 2 * p["nBlocks"]:
        raise ParamError(f"tAvg/sampleEvery={n_avg} samples must be at least 2*nBlocks="
                         f"{2 * p['nBlocks']} (standard errors need several samples per block)")
    if p["detectSteady"] and 3 * p["steadyWindow"] + p["tAvg"] > p["tEnd"]:
        raise ParamError(f"detectSteady=1 needs tEnd={p['tEnd']} >= 3*steadyWindow + tAvg = "
                         f"{3 * p['steadyWindow'] + p['tAvg']:g} (detection span plus averaging)")
    if p["detectSteady"] and p["steadyWindow"] / p["sampleEvery"] < 8:
        raise ParamError(f"steadyWindow={p['steadyWindow']} must hold at least 8 samples "
                         f"(sampleEvery={p['sampleEvery']})")
    for shape in ("layered", "graded"):
        if p[shape] and p["init"]:
            raise ParamError(f"{shape}=1 shapes the random deposit; init={p['init']} starts from a "
                             f"flowing state instead: give one of them")
    if p["perturb"] and not p["init"]:
        raise ParamError(f"perturb={p['perturb']} perturbs a start state: it needs init= (a random "
                         f"deposit is another draw already: change seed)")
    if p["layered"] and p["graded"]:
        raise ParamError("layered=1 and graded=1 are two different starts: give one of them")
    frames_problem = check_every(p["framesEvery"], p["sampleEvery"])
    if frames_problem:
        raise ParamError(frames_problem)
    if p["overlapMax"] <= p["overlapWarn"]:
        raise ParamError(f"overlapMax={p['overlapMax']} must exceed overlapWarn={p['overlapWarn']}")
    d_max = p["Dr"] * (1 + p["poly"]) if p["Sr"] > 0 else 1 + p["poly"]
    if d_max + 2 * p["verletDist"] >= p["L"] / 2:
        raise ParamError(f"L={p['L']} d_s is too short: the largest grain (d={d_max:g}) plus "
                         f"2*verletDist must stay under L/2 (periodic collider)")
    if p["H"] < 2 * d_max:
        raise ParamError(f"H={p['H']} d_s must hold at least two of the largest grains (d={d_max:g})")
    if p["binWidth"] > p["H"] / 4:
        raise ParamError(f"binWidth={p['binWidth']} d_s must be at most H/4={p['H'] / 4:g}")
    return p


def markdown_table(spec=SPEC) -> str:
    """The README's parameter table of ``spec``."""
    rows = ["| name | default | unit | range | meaning |", "|---|---|---|---|---|"]
    for s in spec:
        default = repr(s.default) if s.kind is str else f"{s.default:g}"
        rows.append(f"| `{s.name}` | {default} | {s.unit} | {s.range_text()} | {s.doc} |")
    return "\n".join(rows)


#: parameters that do not change a run's result, left out of its default file name
BOOKKEEPING = ("role", "out", "resume", "overwrite", "ckptEvery", "progressEvery", "timing", "saveScene",
               "framesEvery")
_ALWAYS = ("Dr", "Sr", "theta", "H", "seed")


def _tag_value(v):
    if isinstance(v, str):              # a path: its file name without extension
        base = v.rsplit("/", 1)[-1]
        return "_" + (base[:-3] if base.endswith(".h5") else base)
    return f"{v:g}"


#: parameters that only matter with detectSteady=1
DETECTION = ("steadyWindow", "steadyTol", "precision")

#: parameters that fix the grains (sizes, bed, count): a run started from another's final state
#: (``init``) must share them
GRAIN_DEFINING = ("Dr", "Sr", "H", "L", "poly", "seed")


def check_init(p: dict, init_attrs: dict) -> None:
    """Refuse ``init`` unless it names a complete run with the same grains as ``p``.

    ``init_attrs`` are the root attributes of the init result (lib.run.h5schema.read_run).
    """
    status = str(init_attrs.get("status", "unknown"))
    if status != "complete":
        raise ParamError(f"init={p['init']} is not a complete run (status {status!r})")
    diff = {k: (init_attrs.get(k), p[k]) for k in GRAIN_DEFINING
            if k not in init_attrs or float(init_attrs[k]) != float(p[k])}
    if diff:
        raise ParamError(f"init={p['init']} has other grains than this run (init, given): {diff}; "
                         f"{', '.join(GRAIN_DEFINING)} must agree")


def default_out(p: dict) -> str:
    """Default result path runs/chute-<tags>.h5 for validated parameters ``p``: the mixture,
    slope, height and seed always, then every other result-changing parameter that differs
    from its default, so that different runs never share a name."""
    tags = [f"{k}{p[k]:g}" for k in _ALWAYS]
    tags += [f"{s.name}{_tag_value(p[s.name])}" for s in SPEC
             if s.name not in _ALWAYS + BOOKKEEPING and p[s.name] != s.default]
    return f"runs/chute-{'-'.join(tags)}.h5"


def mixture_key(dr, sr) -> tuple:
    """A mixture's key (Dr, Sr) as floats; the quasi-monodisperse layers share (1, 0)."""
    return (1.0, 0.0) if float(sr) == 0 else (float(dr), float(sr))


def mixture_name(dr, sr) -> str:
    """A mixture's name in tables and messages: 'mono' for the quasi-monodisperse layer
    (Sr = 0, whatever Dr says), else 'Dr 4 Sr 0.75'."""
    return "mono" if float(sr) == 0 else f"Dr {float(dr):g} Sr {float(sr):g}"


def check_every(frames_every, sample_every):
    """None if ``frames_every`` (t0; 0 = no frames) can be sampled by a run sampling every
    ``sample_every`` (t0), else the one-line reason: frames are taken at samples, so the
    interval must be a whole number of sampling periods."""
    if frames_every == 0:
        return None
    ratio = frames_every / sample_every
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * max(ratio, 1.0):
        return (f"framesEvery={frames_every:g} t0 must be 0 (no frames) or a whole multiple of "
                f"sampleEvery={sample_every:g} t0 (frames are taken at samples)")
    return None


def same_result_path(a, b):
    """True if two paths name the same result wherever its repository lies: equal, or the same
    file in a folder of the same name. A result records its ``init`` as an absolute path, so a
    fresh clone elsewhere names the same committed start state by another one."""
    a, b = os.path.normpath(a) if a else "", os.path.normpath(b) if b else ""
    return a == b or (bool(a) and bool(b) and a.split(os.sep)[-2:] == b.split(os.sep)[-2:])


def differing_params(attrs, p):
    """{name: (in the result, wanted)} of the result-changing parameters in which a result's
    root attributes ``attrs`` differ from parameters ``p``; a parameter the result lacks (added
    after it was made) counts at its default; paths compare by :func:`same_result_path`."""
    saved = defaults({s.name: attrs[s.name] for s in SPEC if s.name in attrs})
    ignored = set(BOOKKEEPING)
    if not saved["detectSteady"] and not p["detectSteady"]:
        ignored |= set(DETECTION)          # unused without steady detection
    paths = {s.name for s in SPEC if s.unit == "path"}
    return {k: (saved[k], p[k]) for k in p if k not in ignored and saved[k] != p[k]
            and not (k in paths and same_result_path(saved[k], p[k]))}
