"""Fit the friction law mu* = phi + b I_D (eq. 7) per mixture and per method of measuring it.

    python3 analysis/friction_law.py RUN.h5 [RAMP.h5 ...] --out DIR

Each complete chute result whose flow is 'steady' gives one point (<I_D>, <mu*>) with its
honest errors (lib.run.summary); each theta-ramp file gives one point per window, its errors
scaled to the windows' scatter about the ramp's trend (lib.physics.friction.window_errors; a ramp with
too few windows to measure it is skipped with the reason). Points are
grouped by mixture {Dr; Sr} (Sr = 0 is the quasi-monodisperse reference, whatever Dr says) and
by method (lib/study/frictionmethods.py): 'c' the steady runs, 'a' the slow ramps, 'b' the fast
up-down ramp pairs, 'ramp' ramps at any other rate. Every group with at least three points
at two or more slopes is fitted with errors in both I_D and mu* (lib/physics/friction.py, York's
line: no regression dilution by the windows' scatter in I_D). Writes DIR/friction_law.csv
(columns kind (the method), Dr, Sr, n, phi, phi_err, b, b_err, cov (of phi and b), chi2, dof)
and DIR/friction_law.png.

Runs that are not measured steady flows and campaign tables (summary.h5) are skipped with the
reason. A file that is no readable result is reported in one line (file and reason), the
others are used, and the exit status is 1. Without any fit nothing is written: "no fit: N
steady points, need >= 2 distinct slopes/I", exit status 1.
"""
import argparse
import itertools
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lib.study import aggregate, catalogue, cost, csvtable, frictionmethods, results  # noqa: E402
from lib.campaigns import batch  # noqa: E402
from lib.physics import friction, params  # noqa: E402
from lib.run import inputs, summary  # noqa: E402

FIELDS = ("kind", "Dr", "Sr", "n", "phi", "phi_err", "b", "b_err", "cov", "chi2", "dof")
#: the groups fitted, in this order: the methods of lib/study/frictionmethods.py, then other ramps
KINDS = tuple(frictionmethods.METHODS) + ("ramp",)
STEADY = "c"                    #: the kind of a steady run's point
LOST = frictionmethods.LOST     #: the cost kind of a chute run that gave no point
TO_TARGETS = frictionmethods.TO_TARGETS  #: the cost kind of a run below, an extension: points too
#: legend names of the kinds
KIND_NAMES = {"c": "steady", "a": "slow ramp", "b": "ramp pair", "ramp": "ramp"}


def mixture(attrs):
    """(Dr, Sr) key of a result's attributes (lib.physics.params.mixture_key)."""
    return params.mixture_key(attrs["Dr"], attrs["Sr"])


def load_points(paths, bad=None, costs=None):
    """[(key, kind, theta, I_D, I_D_err, mu, mu_err)] from run and ramp files (kind: the
    method, KINDS); skipped runs and unreadable files are reported on stderr with the reason,
    the latter also appended to the list ``bad`` if given. ``costs``, a dict if given, gets
    {(key, kind): [(theta, wall time in s, work in s), ...]} of the results used, the work
    being the particle-steps it took at the unloaded rate of one core (lib.study.cost.job_cost,
    ramp_cost): a cost that does not depend on how loaded the machine was; chute runs that
    gave no point (failed, unsteady) under the kind LOST: they were paid for all the same;
    the runs below a law's start and the extensions (lib.study.catalogue.is_run_below,
    is_extension) under TO_TARGETS, the law's work at any slope."""
    pts, bad = [], ([] if bad is None else bad)
    for path in paths:
        try:
            kind = inputs.kind_of(path)
            if kind == "campaign table":
                print(f"skip {path}: not a chute or ramp result (a campaign table)", file=sys.stderr)
                continue
            if kind == "theta ramp":
                attrs, ramp = inputs.read_ramp(path)
                kind = frictionmethods.method_of("ramp", attrs) or "ramp"
                # a window's errors understate its scatter: scaled to it (lib.physics.friction)
                try:
                    errs = {q: friction.window_errors(ramp["theta"], ramp[q], ramp[q + "_err"])
                            for q in ("I_D", "mu_star")}
                except ValueError as err:
                    print(f"skip {path}: {err}", file=sys.stderr)
                    continue
                for k in range(len(ramp["t"])):
                    pts.append((mixture(attrs), kind, ramp["theta"][k], ramp["I_D"][k],
                                errs["I_D"][k], ramp["mu_star"][k], errs["mu_star"][k]))
                if costs is not None:
                    costs.setdefault((mixture(attrs), kind), []).append(
                        (float(attrs["theta"]), float(attrs.get("wall_time", np.nan)),
                         cost.ramp_cost(params.defaults(attrs), attrs["ramp_rate"],
                                         attrs["ramp_thetaEnd"])))
                continue
            run = inputs.read_run(path)
        except inputs.BadInput as err:
            print(inputs.report("friction_law.py", err), file=sys.stderr)
            bad.append(path)
            continue
        a = run.attrs
        why = catalogue.why_unusable(a, run.profiles is not None)
        if why:
            print(f"skip {path}: {why}", file=sys.stderr)
        else:
            fs = summary.of(run)
            pts.append((mixture(a), STEADY, a["theta"], fs["I_D"], fs["I_D_err"],
                        fs["mu_star"], fs["mu_star_err"]))
        if costs is not None and np.isfinite(float(a.get("t_reached", np.nan))):
            cost_kind = (LOST if why else TO_TARGETS if catalogue.is_extension(a)
                         or catalogue.is_run_below(a) else STEADY)
            costs.setdefault((mixture(a), cost_kind), []).append(
                (float(a["theta"]), float(a.get("wall_time", np.nan)),
                 cost.job_cost(params.defaults(dict(a, tEnd=a["t_reached"])))[2]))
    return pts



def fittable(sel):
    """'' if points ``sel`` can be fitted (>= 3 points at >= 2 distinct slopes), else why not."""
    n_theta = len({round(p[2], 6) for p in sel})
    if len(sel) >= 3 and n_theta >= 2:
        return ""
    return (f"{len(sel)} point{'s' * (len(sel) != 1)} at {n_theta} distinct slope"
            f"{'s' * (n_theta != 1)}, need >= 2 distinct slopes/I and >= 3 points")


def fit_groups(pts):
    rows = []
    keys = sorted({p[0] for p in pts})
    for key in keys:
        for kind in KINDS:
            sel = [p for p in pts if p[0] == key and p[1] == kind]
            if fittable(sel):
                continue
            x, xe, y, ye = (np.array([p[i] for p in sel], float) for i in (3, 4, 5, 6))
            xe = np.where(np.isfinite(xe), xe, 0.0)
            ye = np.where(np.isfinite(ye) & (ye > 0), ye, np.nanmedian(ye[ye > 0]) if np.any(ye > 0) else 0.01)
            # a ramp's points are successive windows, correlated (in file and time order)
            f = friction.fit_friction_law(x, y, ye, xe, serial=kind != STEADY)
            rows.append(dict(kind=kind, Dr=key[0], Sr=key[1], n=f.n, phi=f.phi, phi_err=f.phi_err,
                             b=f.b, b_err=f.b_err, cov=f.cov, chi2=f.chi2, dof=f.dof))
    return rows


def table_sources(table, directory):
    """Paths of the results in ``directory`` of the campaign table's rows at a slope the
    friction methods start from (lib.study.frictionmethods.is_start_slope): the laws' sources, as
    far as they are there."""
    out = []
    for _, row in batch.read_table(table):
        p = batch.job_params(row)
        path = os.path.join(directory, batch.job_name(row, p) + ".h5")
        if frictionmethods.is_start_slope(p["theta"]) and os.path.exists(path):
            out.append(path)
    return out


def _law_fit(points, point_of):
    """Method c's fit (a fit_groups row) of ``points`` [(path, attrs)], whose load_points
    entries are ``point_of[path]``; None if unfittable."""
    rows = [r for r in fit_groups([q for p, _ in points for q in point_of[p]])
            if r["kind"] == STEADY]
    return rows[0] if rows else None


def target_plan(sources, paths, run_name, stop=None):
    """{mixture key: [lib.study.frictionmethods.Job]}: what brings the method-c law of each source
    to the targets (``campaigns/friction --to-targets``). Nothing for a law that meets them
    with all its points (extensions included: the plan ends as soon as it does); else, in
    rounds k = 1, 2, ..., each waiting for the one before to end: the run k degrees (k
    BELOW) under its start slope from its start state (lib.study.frictionmethods.below), and once
    that has ended, steady or not, the extensions (lib.study.frictionmethods.extensions) of every
    point not extended yet (extensions aside), their factor from the fit of the points other
    than extensions (the runs below included), so the plan does not move as they come in.
    The next round only if the law is still short once all that has ended and its run below
    was a steady flow (where it stops, nothing lower does better). No key for a law that
    cannot be fitted.

    ``sources`` are the laws' start results [(path, attrs)] as campaigns/friction takes them;
    ``paths`` the results of their folder; ``run_name`` the campaign's naming rule
    (lib.campaigns.batch.result_name); ``stop`` the runs' settings below the start slope
    (lib.study.frictionmethods.law_run)."""
    points, extended = {}, set()
    for path in paths:
        kind, _, attrs = results.state(path)
        if kind != "run":
            continue
        if catalogue.is_extension(attrs):          # steady or not: that point had its turn
            extended.add(os.path.basename(str(attrs.get("init", ""))))
        if not catalogue.why_unusable(attrs):
            points.setdefault(mixture(attrs), []).append((path, attrs))
    plan = {}
    for src, src_attrs in sources:
        key = mixture(src_attrs)
        point_of = {p: load_points([p]) for p, _ in points.get(key, [])}   # each read once
        law = _law_fit(points.get(key, []), point_of)
        if law is None:
            continue
        plan[key] = []
        if frictionmethods.target_factor(law["phi_err"], law["b_err"]) <= 1.0:
            continue
        own = [(p, a) for p, a in points[key] if not catalogue.is_extension(a)]
        own_law = _law_fit(own, point_of)
        # an extension's result marks its point extended, so none of these has run yet: the
        # plan goes a round lower only once this list is empty
        ext = frictionmethods.extensions(
            [(p, a) for p, a in own if os.path.basename(p) not in extended],
            own_law["phi_err"], own_law["b_err"], run_name, stop)
        for steps in itertools.count(1):
            low = frictionmethods.below(src, src_attrs, run_name, steps, stop)
            plan[key].append(low)
            ended = results.outcome(os.path.join(os.path.dirname(src), low.out))
            if ended is None:
                break                                 # the extensions wait for it
            if ext or ended != frictionmethods.STEADY:
                plan[key] += ext
                break
    return plan


def plot(pts, rows, path, ax=None):
    """mu*(I_D): the points of ``pts`` (steady ones with their error bars, ramp windows as
    dots) and one line per fit of ``rows``; saved to ``path``, or drawn on ``ax``."""
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 5))
    keys = sorted({p[0] for p in pts})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, key in enumerate(keys):
        mono = key == (1.0, 0.0)
        label = "quasi-monodisperse" if mono else f"Dr={key[0]:g}, Sr={key[1]:g}"
        c = "k" if mono else colors[k % len(colors)]
        for kind, marker in ((STEADY, "o" if mono else "s"), ("a", "."), ("b", "x"), ("ramp", "+")):
            sel = [p for p in pts if p[0] == key and p[1] == kind]
            if not sel:
                continue
            x, xe, y, ye = (np.array([p[i] for p in sel], float) for i in (3, 4, 5, 6))
            if kind == STEADY:
                ax.errorbar(x, y, xerr=xe, yerr=ye, fmt=marker, color=c,
                            mfc="none" if mono else c, label=f"{label} ({KIND_NAMES[kind]})")
            else:                       # hundreds of windows: their bars would hide the law
                ax.plot(x, y, marker, color=c, ms=3, alpha=0.4,
                        label=f"{label} ({KIND_NAMES[kind]} windows)")
        # one line per method: steady points (time-averaged) and ramp windows differ in their
        # errors and a ramp lags behind its slope, so their fits are shown apart
        xs = np.linspace(0, max(p[3] for p in pts) * 1.1, 10)
        for kind, style in ((STEADY, "-"), ("a", "--"), ("b", ":"), ("ramp", "-.")):
            fit = [r for r in rows if (r["Dr"], r["Sr"]) == key and r["kind"] == kind]
            if fit:
                ax.plot(xs, fit[0]["phi"] + fit[0]["b"] * xs, style, color=c, lw=0.8,
                        label=f"{label} fit ({KIND_NAMES[kind]}): phi={fit[0]['phi']:.3f}, b={fit[0]['b']:.2f}")
    ax.set_xlabel(r"$\langle I_\mathcal{D}\rangle$ (eq. 6)")
    ax.set_ylabel(r"$\langle\mu^*\rangle=\langle\tau/P\rangle$")
    ax.set_xlim(left=0)
    ax.legend(fontsize=7 if fig else 6)
    ax.set_title(r"friction law $\mu^*=\phi+b\,I_\mathcal{D}$ (eq. 7)")
    if fig is not None:
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)


def plot_methods(pts, rows, path):
    """The methods compared: one panel per mixture measured by a ramp method as well as by
    steady runs, each method's points and line (docs/study.md, section 2). Nothing written
    (False) if there is no such mixture."""
    keys = sorted({p[0] for p in pts if p[1] != STEADY} & {p[0] for p in pts if p[1] == STEADY})
    if not keys:
        return False
    fig, axes = plt.subplots(1, len(keys), figsize=(4.2 * len(keys), 4), squeeze=False)
    for ax, key in zip(axes[0], keys):
        plot([p for p in pts if p[0] == key], [r for r in rows if (r["Dr"], r["Sr"]) == key], None, ax)
        ax.set_title(f"{params.mixture_name(*key)}: the methods of measuring eq. (7)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("files", nargs="+", help="chute results and theta-ramp results (.h5)")
    ap.add_argument("--out", required=True, help="output directory")
    a = ap.parse_args(argv)
    bad = []
    pts = load_points(a.files, bad)
    rows = fit_groups(pts)
    for key in sorted({p[0] for p in pts}):
        for kind in KINDS:
            sel = [p for p in pts if p[0] == key and p[1] == kind]
            if sel and fittable(sel):
                print(f"no {kind} fit for Dr={key[0]:g} Sr={key[1]:g}: {fittable(sel)}",
                      file=sys.stderr)
    if not rows:
        n_steady = sum(p[1] == STEADY for p in pts)
        n_ramp = sum(p[1] != STEADY for p in pts)
        print(f"friction_law.py: no fit: {n_steady} steady points"
              + (f" and {n_ramp} ramp windows" if n_ramp else "")
              + ", need >= 2 distinct slopes/I (and >= 3 points) in one mixture; nothing written",
              file=sys.stderr)
        return 1
    os.makedirs(a.out, exist_ok=True)
    csvtable.write(os.path.join(a.out, "friction_law.csv"), rows, FIELDS)
    plot(pts, rows, os.path.join(a.out, "friction_law.png"))
    for r in rows:
        print(f"{r['kind']:6s} Dr={r['Dr']:g} Sr={r['Sr']:g} n={r['n']}: phi={r['phi']:.4f} "
              f"+- {r['phi_err']:.4f}, b={r['b']:.3f} +- {r['b_err']:.3f} "
              f"(chi2/dof={r['chi2']:.2f}/{r['dof']})")
    print(f"{len(pts)} points, {len(rows)} fits -> {a.out}/friction_law.csv, friction_law.png")
    if bad:
        print(f"friction_law.py: {len(bad)} of {len(a.files)} files unreadable: {' '.join(bad)}",
              file=sys.stderr)
        return inputs.EXIT_BAD_INPUT
    return 0


if __name__ == "__main__":
    sys.exit(main())
