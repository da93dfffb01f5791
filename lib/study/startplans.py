"""Two plans for a friction law's first points, compared on measured results: the chain and
independent starts; and two ways to average a law's points longer, serial extensions and
parts side by side.

In the chain (campaigns/paper.table, then campaigns/friction: lib.study.frictionmethods
.law_run) a mixture's law points at 19 and 21 deg start from its steady state at the reference
slope (17 deg, the mixture's profile row), so on any number of cores the law's first round
takes the 17 deg run, then the slowest point. With independent starts
(campaigns/independent.table) each point starts from the mixture's deposit (same seed) at its
own slope, all at once, each paying its own transient. The paper's claim (ix), that the
segregated steady state does not depend on the start, is what makes the two plans measure the
same law.

Both laws are fitted from the same 17 deg profile row and the two plans' points (eq. 7,
lib.study.laws.fit_groups). Their difference is judged against the errors of both fits in
quadrature (which ignores that they share the 17 deg point: the z is, if anything, too
small) and against the study's targets (lib.study.frictionmethods.TARGET). The critical path
of each plan is counted in simulated time (t0) and in work (core-seconds at the unloaded rate,
lib.study.cost.work_seconds: on equal cores the wall time of the path).

An extension averages a steady point longer by continuing its flow (lib.study.frictionmethods
.extension). Split into parts (campaigns/split.table), each part starts from a perturbed copy
of the same state (chute.py ``perturb``), runs a few correlation times to part ways with the
others, then averages its share: the same averaging, side by side. :func:`compare_split` fits
the law both ways (the same points, the extensions or their parts) and compares each
extension's point with the mean of its parts.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lib.physics import params
from lib.study import frictionmethods, laws

__all__ = ["Plan", "Comparison", "first_round", "independent_points", "compare", "work_factor",
           "SplitPoint", "SplitComparison", "split_parts", "compare_split"]

#: the role of a law point (lib.physics.params.ROLES), whatever its start
LAW_ROLE = "law"


@dataclasses.dataclass(frozen=True)
class Plan:
    """One plan's law and critical path. ``fit``: the lib.study.laws.fit_groups row (phi,
    phi_err, b, b_err, chi2, dof, n), None if unfittable; ``names``: the results its points
    come from, the profile row first, ``thetas`` (deg) and ``works`` (core-s) theirs in the
    same order; ``path_t0``: t0 simulated on the critical path; ``path_work``: core-s on it."""

    fit: dict | None
    names: tuple
    path_t0: float
    path_work: float
    thetas: tuple = ()
    works: tuple = ()

    @property
    def work(self) -> float:
        """core-s of all its runs."""
        return sum(self.works)


@dataclasses.dataclass(frozen=True)
class Comparison:
    """The two plans of one mixture ``mixture`` (Dr, Sr). ``z_phi``, ``z_b``: the difference
    independent - chain in the errors of both in quadrature; ``within_targets``: both
    differences within lib.study.frictionmethods.TARGET's phi_err and b_err."""

    mixture: tuple
    chain: Plan
    independent: Plan
    z_phi: float
    z_b: float
    within_targets: bool

    @property
    def path_ratio(self) -> float:
        """Critical path of the chain over that of independent starts, in work (> 1: the
        independent plan ends sooner on enough cores)."""
        return self.chain.path_work / self.independent.path_work


def first_round(cat, mixture):
    """(profile row, [law runs started from it]) of ``mixture`` in the catalogue ``cat``
    (lib.study.catalogue.Catalogue): the chain's first round, without the rounds that bring a
    law to its targets (runs below, extensions, continuations). (None, []) without a profile row."""
    row = cat.profile_row(mixture)
    if row is None:
        return None, []
    return row, [e for e in cat.of_mixture(mixture)
                 if e.kind == "run" and e.role == LAW_ROLE and e.start == row.name + ".h5"]


def independent_points(cat, mixture):
    """The law runs of ``mixture`` in the catalogue ``cat`` that start from a deposit (no
    ``init``): the points of independent starts."""
    return [e for e in cat.of_mixture(mixture)
            if e.kind == "run" and e.role == LAW_ROLE and not e.start]


def _plan(row, points_of, runs, after_row):
    """A :class:`Plan` of the profile row ``row`` and its law ``runs``; ``after_row``: whether
    the runs wait for the row (the chain) or start with it."""
    pts = [p for e in [row, *runs] for p in points_of(e)]
    fits = [f for f in laws.fit_groups(pts) if f["kind"] == laws.STEADY]
    slowest_t = max((e.t_reached for e in runs), default=0.0)
    slowest_w = max((e.work for e in runs), default=0.0)
    if after_row:
        path_t0, path_w = row.t_reached + slowest_t, row.work + slowest_w
    else:
        path_t0, path_w = max(row.t_reached, slowest_t), max(row.work, slowest_w)
    every = [row, *runs]
    return Plan(fit=fits[0] if fits else None, names=tuple(e.name for e in every),
                path_t0=path_t0, path_work=path_w, thetas=tuple(e.theta for e in every), works=tuple(e.work for e in every))


def compare(paper, independent, mixture, points_of=None):
    """The :class:`Comparison` of the chain (catalogue ``paper``) and independent starts
    (catalogue ``independent``) for ``mixture`` (Dr, Sr); None if either plan has no
    measured steady point above the profile row. ``points_of(entry)`` gives an entry's law
    points (default lib.study.laws.points of it alone: a measured steady run gives one)."""
    points_of = points_of or (lambda e: laws.points([e]))
    key = params.mixture_key(*mixture)
    row, chain_runs = first_round(paper, key)
    ind_runs = independent_points(independent, key)
    chain_runs = [e for e in chain_runs if e.steady]
    ind_runs = [e for e in ind_runs if e.steady]
    if row is None or not row.steady or not chain_runs or not ind_runs:
        return None
    chain = _plan(row, points_of, chain_runs, after_row=True)
    ind = _plan(row, points_of, ind_runs, after_row=False)
    if chain.fit is None or ind.fit is None:
        return None
    z = {q: (ind.fit[q] - chain.fit[q]) / math.hypot(ind.fit[q + "_err"], chain.fit[q + "_err"])
         for q in ("phi", "b")}
    within = all(abs(ind.fit[q] - chain.fit[q]) <= frictionmethods.TARGET[q + "_err"]
                 for q in ("phi", "b"))
    return Comparison(mixture=key, chain=chain, independent=ind, z_phi=z["phi"], z_b=z["b"],
                      within_targets=within)


def work_factor(comparisons):
    """The median, over the law points of ``comparisons`` (:class:`Comparison`) measured both
    ways at the same slope, of a point's work started from the deposit over its work after
    the profile row: what a law point costs more (or less) with independent starts
    (lib.campaigns.estimate.study_graph's ``from_deposit``). NaN without such a pair."""
    ratios = []
    for c in comparisons:
        chain = dict(zip(c.chain.thetas[1:], c.chain.works[1:]))
        for th, w in zip(c.independent.thetas[1:], c.independent.works[1:]):
            if th in chain and chain[th] > 0:
                ratios.append(w / chain[th])
    return float(np.median(ratios)) if ratios else math.nan


@dataclasses.dataclass(frozen=True)
class SplitPoint:
    """One extension and its parts: slope ``theta`` (deg); ``serial_t0``, the extension's
    simulated time, and ``part_t0``, its longest part's (t0: each one's wall time on its own
    core); ``works`` (extension, parts in all), core-s; ``n_parts`` run, ``n_steady`` of them
    measured steady flows (a part that fails its own steadiness test is paid for, and gives no
    point); ``z_I_D``, ``z_mu``: the steady parts' error-weighted mean less the extension's, in
    both errors in quadrature (NaN without a steady part)."""

    theta: float
    serial_t0: float
    part_t0: float
    works: tuple
    n_parts: int
    n_steady: int
    z_I_D: float
    z_mu: float


@dataclasses.dataclass(frozen=True)
class SplitComparison:
    """A mixture's law with its extensions (``serial``) and with their parts instead
    (``split``), each a :class:`Plan` whose path is the slowest extension or part; ``points``
    the :class:`SplitPoint` s; ``z_phi``, ``z_b`` and ``within_targets`` as in
    :class:`Comparison`."""

    mixture: tuple
    serial: Plan
    split: Plan
    points: tuple
    z_phi: float
    z_b: float
    within_targets: bool


def split_parts(paper, split, mixture):
    """[(extension, [its parts])] of ``mixture``: each extension of the catalogue ``paper``
    (role 'extension') with the complete runs of the catalogue ``split`` that start from the
    same state at the same slope, steady or not; extensions without parts left out."""
    key = params.mixture_key(*mixture)
    parts = [e for e in split.of_mixture(key) if e.kind == "run" and e.status == "complete"]
    out = []
    for x in paper.of_mixture(key):
        if x.kind == "run" and x.role == "extension" and x.steady:
            mine = [e for e in parts if e.start == x.start and abs(e.theta - x.theta) < 1e-6]
            if mine:
                out.append((x, mine))
    return out


def _mean(values, errs):
    w = 1.0 / np.square(errs)
    return float(np.sum(w * values) / np.sum(w)), float(1.0 / math.sqrt(np.sum(w)))


def compare_split(paper, split, mixture, points_of=None):
    """The :class:`SplitComparison` of ``mixture`` (Dr, Sr): its method-c law from the
    catalogue ``paper`` (every steady law point: profile row, law runs, runs below, the
    extensions) against the same law with each extension that has parts in the catalogue
    ``split`` replaced by them; None without such an extension or if either law is
    unfittable. ``points_of`` as in :func:`compare`."""
    points_of = points_of or (lambda e: laws.points([e]))
    key = params.mixture_key(*mixture)
    pairs = split_parts(paper, split, key)
    if not pairs:
        return None
    law = [e for e in paper.of_mixture(key) if e.kind == "run" and e.steady
           and e.role in ("profile", "continued", "law", "law-continued", "below", "extension")
           and (e.role != "profile" or e.own_start)]
    extended = {x.name for x, _ in pairs}
    kept = [e for e in law if e.name not in extended]
    every_part = [p for _, ps in pairs for p in ps]

    def plan(entries, slow):
        pts = [p for e in entries if e.steady for p in points_of(e)]
        fits = [f for f in laws.fit_groups(pts) if f["kind"] == laws.STEADY]
        return Plan(fit=fits[0] if fits else None, names=tuple(e.name for e in entries),
                    path_t0=max(e.t_reached for e in slow), path_work=max(e.work for e in slow),
                    thetas=tuple(e.theta for e in entries), works=tuple(e.work for e in slow))

    serial = plan(law, [x for x, _ in pairs])
    parted = plan(kept + every_part, every_part)
    if serial.fit is None or parted.fit is None:
        return None
    points = []
    for x, ps in pairs:
        (px,) = points_of(x)
        good = [p for p in ps if p.steady]
        z = [math.nan, math.nan]
        if good:
            pp = np.array([points_of(p)[0][3:] for p in good], float)  # I_D, err, mu*, err
            for k, col in enumerate((0, 2)):
                m, err = _mean(pp[:, col], pp[:, col + 1])
                z[k] = (m - px[3 + col]) / math.hypot(err, px[4 + col])
        points.append(SplitPoint(theta=x.theta, serial_t0=x.t_reached,
                                 part_t0=max(p.t_reached for p in ps),
                                 works=(x.work, sum(p.work for p in ps)), n_parts=len(ps),
                                 n_steady=len(good), z_I_D=z[0], z_mu=z[1]))
    zf = {q: (parted.fit[q] - serial.fit[q]) / math.hypot(parted.fit[q + "_err"],
                                                          serial.fit[q + "_err"])
          for q in ("phi", "b")}
    within = all(abs(parted.fit[q] - serial.fit[q]) <= frictionmethods.TARGET[q + "_err"]
                 for q in ("phi", "b"))
    return SplitComparison(mixture=key, serial=serial, split=parted, points=tuple(points),
                           z_phi=zf["phi"], z_b=zf["b"], within_targets=within)
