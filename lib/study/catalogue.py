"""The study's catalogue: every result of a results folder, read once, as a typed entry that
says what the result *is* (its role), what it started from, how it ended and what it cost.

A role is given to a job when it is planned (the bookkeeping parameter ``role``, lib.physics.params,
written into the result as its ``role`` attribute, as a signac state point stores a job's
identity). Results written before the role was recorded get it from the chain rules below,
once, when they are read (:func:`role_of`):

============== ============================================================================
role           what the result is
============== ============================================================================
profile        a mixture's run from a deposit: its row of the study (the campaign's seed)
replica        a run from a deposit like a profile run, with another seed
continued      a profile run continued at its slope from its final state (not steady by its cap)
law            a friction-law point: a run up from the mixture's start state (method c,
               campaigns/friction), or from its deposit (campaigns/independent.table)
below          a friction-law run under the start slope, from the start state
law-continued  a law or below run continued at its slope (not steady by its cap)
extension      a steady result averaged longer at its slope (detectSteady=0, averaged whole)
ramp           a theta ramp (the paper's method a, or b)
stopping       a step of a staircase down from a steady flow, to find where the layer stops
               (lib.study.stopping); never a law point
============== ============================================================================

The rules of the chain read the attributes a run records about its start: ``init`` (the
result it started from), ``init_theta`` (that result's slope) and ``deposit_theta`` (the slope
of the run from a deposit the chain began with, lib.run.runfiles.deposit_theta).

    >>> cat = catalogue.read("campaigns/results/paper")
    >>> [e.name for e in cat.of_role("law")]
    >>> cat.profile_row((4.0, 0.75), 17.0).run.summary["mu_star"]
"""
from __future__ import annotations

import dataclasses
import math
import os
import typing

from lib.physics import params
from lib.run import h5schema, inputs, runfiles
from lib.study import cost, frictionmethods, results

__all__ = ["ROLES", "Entry", "Catalogue", "read", "entry", "of_files", "role_of", "why_unusable",
           "continues_at_its_slope", "is_extension", "is_run_below", "is_run_up",
           "is_continuation", "is_own_start", "profile_rank"]

#: role -> what a result of that role is (the vocabulary of the ``role`` parameter)
ROLES = params.ROLES


#: '' for a measured steady flow, else why not (lib.study.results.why_unusable)
why_unusable = results.why_unusable


def continues_at_its_slope(attrs):
    """True for a run started (``init=``) from a result at its own ``theta`` (recorded as
    ``init_theta``): more of the same flow, whether a profile run's (:func:`is_continuation`)
    or a friction-law run's (lib.study.frictionmethods.continuation). False for runs written
    before ``init_theta`` was recorded."""
    return bool(attrs.get("init")) and abs(float(attrs.get("init_theta", math.nan))
                                            - float(attrs["theta"])) < 1e-6


def is_extension(attrs):
    """True for a run that averages a steady flow longer (lib.study.frictionmethods.extension):
    it continues a result at its slope (:func:`continues_at_its_slope`) and averages from its
    start (detectSteady=0). A point of a friction law of its own, never a profile run."""
    return continues_at_its_slope(attrs) and not int(attrs.get("detectSteady", 1))


def _start_above(attrs):
    """deg: how much steeper the ``init=`` result a run started from was (``init_theta`` less
    the run's slope; negative if gentler), NaN without init or without ``init_theta``."""
    if not attrs.get("init"):
        return math.nan
    return float(attrs.get("init_theta", math.nan)) - float(attrs["theta"])


def is_run_below(attrs):
    """True for a run started (``init=``) from a result at a steeper slope (recorded as
    ``init_theta``): the run under a law's start slope (lib.study.frictionmethods.below). Law
    runs go up from their start, continuations stay at their slope."""
    return _start_above(attrs) > 1e-6


def is_run_up(attrs):
    """True for a run started (``init=``) from a result at a gentler slope (``init_theta``): a
    law run above its start (lib.study.frictionmethods.law_run), the counterpart of
    :func:`is_run_below`."""
    return _start_above(attrs) < -1e-6


def is_continuation(attrs):
    """True for a run that continues a profile run at its own slope
    (:func:`continues_at_its_slope`) in a chain that began from a deposit at that slope
    (lib.run.runfiles.deposit_theta): a profile run like its init (Dr 3 Sr 1/4, not steady by
    its 2000 t0 cap). Not one: runs with ``init=`` at another slope (friction-law runs), the
    continuation of such a run (lib.study.frictionmethods.plan: a law run not steady by its
    cap), extensions (:func:`is_extension`), and those written before ``init_theta`` was
    recorded."""
    return (continues_at_its_slope(attrs) and not is_extension(attrs)
            and abs(runfiles.deposit_theta(attrs) - float(attrs["theta"])) < 1e-6)


def is_own_start(attrs):
    """True for a run from the campaign's own deposit (campaigns/paper.table): the graded one
    for a mixture, the random one for the quasi-monodisperse layer (Sr = 0)."""
    return bool(attrs.get("graded")) == (float(attrs["Sr"]) > 0) and not attrs.get("layered")


def role_of(attrs, kind="run"):
    """The role of a result (:data:`ROLES`) from its root attributes: the one recorded when
    its job was planned, else the one today's chain rules give (results written before roles
    were recorded). ``kind`` is 'run' or 'ramp' (lib.study.results.kind_of)."""
    if kind == "ramp":
        return "ramp"
    recorded = attrs.get("role", "")
    if recorded:
        return str(recorded)
    if not attrs.get("init"):
        return "profile" if int(attrs.get("seed", 1)) == params.defaults()["seed"] else "replica"
    if is_extension(attrs):
        return "extension"
    if is_continuation(attrs):
        return "continued"
    if continues_at_its_slope(attrs):
        return "law-continued"
    if is_run_below(attrs):
        return "below"
    return "law"


def profile_rank(attrs, theta, has_profiles=True):
    """The rule that picks a mixture's profile run at slope ``theta`` (its row in the study's
    table and figures) among its results: a sort key (lowest first), or None if the result
    cannot be it.

    Candidates are runs from a deposit and their continuations (:func:`is_continuation`; not
    the ``init=`` runs at other slopes) at ``theta`` or, at the campaign's slope, at any slope
    its methods may start from (lib.study.frictionmethods.is_start_slope: a mixture that stops
    at 17 deg is shown where it flows): a measured steady flow (:func:`why_unusable`) first,
    then the lowest slope, then a run from a deposit before a continuation, then the
    campaign's own start (:func:`is_own_start`), then the lowest seed (a campaign row; other
    seeds are its replicas).
    """
    th = float(attrs["theta"])
    at_theta = abs(th - theta) < 1e-6
    campaign = abs(theta - params.THETA0) < 1e-6 and frictionmethods.is_start_slope(th)
    continued = is_continuation(attrs)
    if (attrs.get("init") and not continued) or not (at_theta or campaign):
        return None
    return (bool(why_unusable(attrs, has_profiles)), round(th, 6), continued,
            not is_own_start(attrs), int(attrs["seed"]))


@dataclasses.dataclass(frozen=True)
class Entry:
    """One result of a results folder.

    path : str, the file; name : its file name without '.h5'; kind : 'run' or 'ramp';
    role : one of :data:`ROLES`; start : file name of the result it started from ('' for a
    run from a deposit; a ramp's ``source``); mixture : (Dr, Sr), lib.physics.params.mixture_key;
    theta : deg (a ramp's start slope); H, L : d_s; seed; status : 'complete' or
    'failed: ...'; usable : '' for a measured steady flow, else why not
    (:func:`why_unusable`; ramps: '' when complete); t_reached : t0 simulated;
    work : core-seconds by the cost model (lib.study.cost.work_seconds), NaN for ramps;
    attrs : the root attributes; run : the h5schema.Run (chute runs, read once), None for
    ramps, whose ``ramp`` is (attrs, datasets).
    """

    path: str
    name: str
    kind: str
    role: str
    start: str
    mixture: tuple
    theta: float
    H: float
    L: float
    seed: int
    status: str
    usable: str
    t_reached: float
    work: float
    attrs: dict
    run: typing.Any = None
    ramp: typing.Any = None

    @property
    def steady(self) -> bool:
        """A measured steady flow (chute runs) or a complete ramp."""
        return self.usable == ""

    @property
    def own_start(self) -> bool:
        """A chute run from the campaign's own deposit (:func:`is_own_start`: the graded one
        for a mixture, the random one for the quasi-monodisperse layer); False for the other
        starts of a mixture (campaigns/starts.table)."""
        return self.kind == "run" and is_own_start(self.attrs)


def entry(path, kind=None):
    """The :class:`Entry` of the one result at ``path`` (``kind`` 'run' or 'ramp', by
    lib.study.results.kind_of if not given); raises lib.run.h5schema.Unreadable (or
    ValueError: no result) if it cannot be read as one."""
    kind = kind or results.kind_of(path)
    if kind not in ("run", "ramp"):
        raise ValueError(f"{path}: not a chute or theta-ramp result")
    return _entry(path, kind)


def _entry(path, kind, held=None):
    """The entry of ``path``, from what lib.run.h5schema.read_result gave (``held``) if given."""
    if kind == "ramp":
        a, data = held if held is not None else h5schema.read_ramp(path)
        src = str(a.get("ramp_source", a.get("source", "")))
        run, ramp = None, (a, data)
        usable = "" if a.get("status") == "complete" else f"status {a.get('status')!r}"
        theta = float(a.get("theta", a.get("ramp_theta0", math.nan)))
        work = math.nan
    else:
        run = held if held is not None else h5schema.read_run(path)
        a, ramp = run.attrs, None
        src = str(a.get("init", "") or "")
        usable = why_unusable(a, run.profiles is not None)
        theta = float(a["theta"])
        work = cost.work_seconds(a)
    return Entry(path=path, name=os.path.basename(path)[:-3], kind=kind, role=role_of(a, kind),
                 start=os.path.basename(src), mixture=params.mixture_key(a["Dr"], a["Sr"]),
                 theta=theta, H=float(a.get("H", math.nan)), L=float(a.get("L", math.nan)),
                 seed=int(a.get("seed", 1)), status=str(a.get("status", "")), usable=usable,
                 t_reached=float(a.get("t_reached", math.nan)), work=work, attrs=a, run=run,
                 ramp=ramp)


class Catalogue(typing.Sequence):
    """The entries of one or more results folders, in file-name order: a sequence of
    :class:`Entry`, with the study's questions as methods."""

    def __init__(self, entries):
        self.entries = list(entries)

    def __getitem__(self, i):
        return self.entries[i]

    def __len__(self):
        return len(self.entries)

    def of_role(self, *roles):
        """Entries whose role is one of ``roles``."""
        unknown = set(roles) - set(ROLES)
        if unknown:
            raise ValueError(f"catalogue: unknown role(s) {sorted(unknown)}; known {list(ROLES)}")
        return [e for e in self.entries if e.role in roles]

    def runs(self):
        """The chute runs' entries (no ramps)."""
        return [e for e in self.entries if e.kind == "run"]

    def ramps(self):
        """The theta ramps' entries."""
        return [e for e in self.entries if e.kind == "ramp"]

    def of_mixture(self, mixture):
        """Entries of the mixture ``mixture`` ((Dr, Sr), any spelling of the mono layer)."""
        key = params.mixture_key(*mixture)
        return [e for e in self.entries if e.mixture == key]

    def mixtures(self):
        """The mixtures present, sorted."""
        return sorted({e.mixture for e in self.entries})

    def profile_row(self, mixture, theta=None):
        """The entry that is the mixture's row at ``theta`` (deg; the reference slope by
        default), by :func:`profile_rank`; None if it has none."""
        theta = params.THETA0 if theta is None else theta
        ranked = [(k, os.path.basename(e.path), e) for e in self.of_mixture(mixture)
                  if e.kind == "run"
                  for k in [profile_rank(e.attrs, theta, e.run.profiles is not None)]
                  if k is not None]
        return min(ranked, key=lambda r: r[:2])[2] if ranked else None   # then file name

    def chain(self, entry):
        """``entry`` and the results it started from, back to the first that is in the
        catalogue (its ``start``, that one's, ...)."""
        out, seen = [entry], {entry.name}
        while out[-1].start:
            try:
                e = self.by_name(out[-1].start)
            except KeyError:
                break
            if e.name in seen:
                break
            out.append(e)
            seen.add(e.name)
        return out

    def by_name(self, name):
        """The entry of the file name ``name`` (with or without '.h5'), KeyError if absent."""
        stem = name[:-3] if name.endswith(".h5") else name
        for e in self.entries:
            if e.name == stem:
                return e
        raise KeyError(f"catalogue: no result named {stem!r}")


def of_files(paths):
    """(Catalogue, skipped, bad) of the result files ``paths`` named by a user, in the order
    given (a command line's): ``skipped`` [(path, reason)] the readable HDF5 files that are no
    chute or ramp result (a campaign table), ``bad`` [lib.run.inputs.BadInput] the files that
    cannot be read (lib.run.inputs says why, in one line)."""
    entries, skipped, bad = [], [], []
    for path in paths:
        try:
            kind = inputs.kind_of(path)
            if kind == "campaign table":
                skipped.append((path, "not a chute or ramp result (a campaign table)"))
                continue
            if kind not in ("chute run", "theta ramp"):
                inputs.read_run(path)           # raises BadInput, saying what it is
            kind = "ramp" if kind == "theta ramp" else "run"
            try:
                entries.append(_entry(path, kind))
            except h5schema.Unreadable as err:
                what = "theta-ramp" if kind == "ramp" else "chute"
                raise inputs.BadInput(path, f"not a readable {what} result: {err.reason}") from None
        except inputs.BadInput as err:
            bad.append(err)
    return Catalogue(entries), skipped, bad


def _finished(directory):
    """[(path, kind, what it holds)] of the finished results (status 'complete' or 'failed:
    ...') directly in ``directory`` and in its ``ramps/``, in the order of
    lib.study.results.finished, each file opened once (lib.run.h5schema.read_result):
    temporaries, summary tables, unreadable and foreign files are left out."""
    out = []
    for p in results.result_paths(directory):
        try:
            kind, held = h5schema.read_result(p)
        except h5schema.Unreadable:
            continue
        if kind is None:
            continue
        if results.is_finished(str((held[0] if kind == "ramp" else held.attrs).get("status", ""))):
            out.append((p, kind, held))
    return out


def read(*directories):
    """The catalogue of the finished results in ``directories`` (each with its ``ramps/``
    subfolder, lib.study.results.finished), every file opened once. The committed results'
    speed, which calibrates the cost model (lib.study.cost.calibrated_rate), is taken from
    what was read when they are among them."""
    entries = []
    for d in directories:
        found = _finished(d)
        if os.path.abspath(d) == os.path.abspath(cost.COMMITTED):
            cost.calibrated_rate(cost.COMMITTED, attrs=[
                held.attrs for p, kind, held in found
                if kind == "run" and os.path.dirname(p) == d.rstrip(os.sep)])
        entries += [_entry(p, kind, held) for p, kind, held in found]
    return Catalogue(sorted(entries, key=lambda e: (os.path.dirname(e.path),
                                                    os.path.basename(e.path))))
