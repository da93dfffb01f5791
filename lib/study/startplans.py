"""Two plans for a friction law's first points, compared on measured results: the chain and
independent starts.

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
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from lib.physics import params
from lib.study import frictionmethods, laws

__all__ = ["Plan", "Comparison", "first_round", "independent_points", "compare", "work_factor"]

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
