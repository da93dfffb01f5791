"""Fit the friction law mu* = phi + b I_D (eq. 7) per mixture and per method of measuring it.

    python3 analysis/friction_law.py RUN.h5 [RAMP.h5 ...] --out DIR

Each complete chute result whose flow is 'steady' gives one point (<I_D>, <mu*>) with its
honest errors (lib.run.summary); each theta-ramp file gives one point per window, its errors
scaled to the windows' scatter about the ramp's trend (lib.physics.lawfit.window_errors; a ramp with
too few windows to measure it is skipped with the reason). Points are
grouped by mixture {Dr; Sr} (Sr = 0 is the quasi-monodisperse reference, whatever Dr says) and
by method (lib/study/frictionmethods.py): 'c' the steady runs, 'a' the slow ramps, 'b' the fast
up-down ramp pairs, 'ramp' ramps at any other rate. Every group with at least three points
at two or more slopes is fitted with errors in both I_D and mu* (lib/physics/lawfit.py, York's
line: no regression dilution by the windows' scatter in I_D). Writes DIR/friction_law.csv
(columns kind (the method), Dr, Sr, n, phi, phi_err, b, b_err, cov (of phi and b), chi2, dof)
and DIR/friction_law.png.

Runs that are not measured steady flows and campaign tables (summary.h5) are skipped with the
reason. A file that is no readable result is reported in one line (file and reason), the
others are used, and the exit status is 1. Without any fit nothing is written: "no fit: N
steady points, need >= 2 distinct slopes/I", exit status 1.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lib.study import catalogue, csvtable, laws  # noqa: E402
from lib.physics import params  # noqa: E402
from lib.run import inputs  # noqa: E402

FIELDS = laws.FIELDS
KINDS = laws.KINDS              #: the groups fitted: lib.study.laws
STEADY = laws.STEADY            #: the kind of a steady run's point
LOST = laws.LOST                #: the cost kind of a chute run that gave no point
TO_TARGETS = laws.TO_TARGETS    #: the cost kind of a run below, an extension: points too
#: legend names of the kinds
KIND_NAMES = {"c": "steady", "a": "slow ramp", "b": "ramp pair", "ramp": "ramp"}
# the law's pure functions live in lib.study.laws (campaigns/friction uses them too)
fittable, fit_groups, points = laws.fittable, laws.fit_groups, laws.points


def load_points(paths, bad=None, costs=None):
    """lib.study.laws.points of the run and ramp files ``paths`` (a command line's: each read
    once into a catalogue, lib.study.catalogue.of_files); skipped results and unreadable files
    are reported on stderr with the reason, the latter also appended to the list ``bad`` if
    given. ``costs`` as lib.study.laws.points takes it."""
    cat, skipped, unreadable = catalogue.of_files(paths)
    bad = [] if bad is None else bad
    for err in unreadable:
        print(inputs.report("friction_law.py", err), file=sys.stderr)
        bad.append(err.path)
    for path, why in skipped:
        print(f"skip {path}: {why}", file=sys.stderr)
    return points_of(cat, costs)


def points_of(entries, costs=None):
    """lib.study.laws.points of catalogue ``entries``, each entry that gives no point reported
    on stderr with the reason."""
    skipped = []
    pts = laws.points(entries, costs, skipped)
    for path, why in skipped:
        print(f"skip {path}: {why}", file=sys.stderr)
    return pts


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
