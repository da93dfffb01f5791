"""Is a theta ramp slow enough? Compare its points with steady runs of the same mixture.

    python3 analysis/ramp_vs_steady.py RAMP.h5 STEADY.h5 [STEADY.h5 ...] [--out FILE.md]

For each steady run (complete, 'steady') whose slope lies inside the ramp's range, a line
through the ramp windows within +-``--dtheta`` degrees of that slope gives the ramp's value
there (error from the scatter, widened for correlated windows) to compare with the steady <I_D>, <mu*>:
z = difference / combined error. |z| < 2 for both says the ramp is quasi-steady there.
A ramp file that cannot be read stops the script with one line (file and reason); an
unreadable steady file is reported the same way and the others are compared (exit status 1).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from lib.study import catalogue  # noqa: E402
from lib.run import inputs, summary  # noqa: E402
from lib.physics import stats  # noqa: E402


def ramp_value_at(theta, v, v_err, theta_s):
    """A ramp's value of v at slope theta_s from its windows near it, and the error.

    A straight line in theta through the windows (they span +-dtheta, across which v changes)
    is evaluated at theta_s; its error is the least-squares one from the scatter about the
    line, widened for the correlation of successive windows (lib.physics.stats.serial_factor of the
    residuals in window order). One window: its own value and error.
    """
    if len(v) == 1:
        return float(v[0]), float(v_err[0])
    if len(v) < 4:
        return float(np.mean(v)), float(np.std(v, ddof=1) / np.sqrt(len(v)))
    x = theta - theta_s
    a = np.vstack([np.ones_like(x), x]).T
    coef, *_ = np.linalg.lstsq(a, v, rcond=None)
    resid = v - a @ coef
    s2 = np.sum(resid ** 2) / (len(v) - 2)
    err = np.sqrt(s2 * np.linalg.inv(a.T @ a)[0, 0])
    return float(coef[0]), float(err * stats.serial_factor(resid))


def compare(ramp_path, steady_paths, dtheta=0.5, bad=None):
    """(ramp attributes, one row per steady run compared) of the files named; raises
    inputs.BadInput for an unreadable ramp; unreadable steady files are reported and appended
    to ``bad``."""
    cat, _, unreadable = catalogue.of_files([ramp_path])
    if unreadable:
        raise unreadable[0]
    if not cat.ramps():
        inputs.read_ramp(ramp_path)         # raises BadInput: what it is instead
    steady, _, unreadable = catalogue.of_files(steady_paths)
    for err in unreadable:
        print(inputs.report("ramp_vs_steady.py", err), file=sys.stderr)
        if bad is not None:
            bad.append(err.path)
    return compare_entries(cat.ramps()[0], steady.runs(), dtheta)


def compare_entries(ramp, steady, dtheta=0.5):
    """(ramp attributes, one row per steady run compared) of the catalogue entries ``ramp``
    (a theta ramp) and ``steady`` (chute runs: those of the ramp's mixture that are measured
    steady flows inside its range are compared, lib.study.catalogue); raises inputs.BadInput
    for a ramp without any window."""
    ra, pts = ramp.ramp
    rows = []
    if not len(pts["theta"]):
        raise inputs.BadInput(ramp.path, "a theta-ramp result without any window")
    lo, hi = np.min(pts["theta"]), np.max(pts["theta"])
    for e in steady:
        run, a = e.run, e.attrs
        if e.mixture != ramp.mixture or not e.steady:
            continue
        if not lo - dtheta <= a["theta"] <= hi + dtheta:
            continue
        sel = np.abs(pts["theta"] - a["theta"]) <= dtheta
        if not sel.any():
            continue
        fs = summary.of(run)
        row = dict(theta=a["theta"], n_windows=int(sel.sum()), steady_I_D=fs["I_D"],
                   steady_I_D_err=fs["I_D_err"], steady_mu_star=fs["mu_star"],
                   steady_mu_star_err=fs["mu_star_err"])
        for q in ("I_D", "mu_star"):
            row[f"ramp_{q}"], row[f"ramp_{q}_err"] = ramp_value_at(
                pts["theta"][sel], pts[q][sel], pts[q + "_err"][sel], a["theta"])
            row[f"z_{q}"] = (row[f"ramp_{q}"] - row[f"steady_{q}"]) / np.hypot(
                row[f"ramp_{q}_err"], row[f"steady_{q}_err"])
        rows.append(row)
    return ra, rows


def per_slope(rows):
    """``rows`` of :func:`compare` merged by slope: the steady runs at one slope (replicas) are
    one measurement of it, their inverse-variance mean and its error, compared once with the
    ramp's value there (the same for all of them); z recomputed. Each replica compared with
    that one ramp value would count the ramp's error as many times."""
    out = []
    for theta in sorted({r["theta"] for r in rows}):
        same = [r for r in rows if r["theta"] == theta]
        row = dict(same[0], n_steady=len(same))
        for q in ("I_D", "mu_star"):
            v = np.array([r[f"steady_{q}"] for r in same])
            w = 1.0 / np.array([r[f"steady_{q}_err"] for r in same]) ** 2
            row[f"steady_{q}"] = float(np.sum(w * v) / np.sum(w))
            row[f"steady_{q}_err"] = float(1.0 / np.sqrt(np.sum(w)))
            row[f"z_{q}"] = (row[f"ramp_{q}"] - row[f"steady_{q}"]) / np.hypot(
                row[f"ramp_{q}_err"], row[f"steady_{q}_err"])
        out.append(row)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("ramp")
    ap.add_argument("steady", nargs="+")
    ap.add_argument("--dtheta", type=float, default=0.5)
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    bad = []
    try:
        ra, rows = compare(a.ramp, a.steady, a.dtheta, bad)
    except inputs.BadInput as err:
        print(inputs.report("ramp_vs_steady.py", err), file=sys.stderr)
        return 1
    lines = [f"# Ramp {os.path.basename(a.ramp)} (rate {ra['ramp_rate']:g} deg/t0) against "
             f"steady runs", "",
             "| theta | windows | ramp <I_D> | steady <I_D> | z | ramp <mu*> | steady <mu*> | z | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ok = abs(r["z_I_D"]) < 2 and abs(r["z_mu_star"]) < 2
        lines.append(f"| {r['theta']:g} | {r['n_windows']} | {r['ramp_I_D']:.4f} ± "
                     f"{r['ramp_I_D_err']:.4f} | {r['steady_I_D']:.4f} ± {r['steady_I_D_err']:.4f} "
                     f"| {r['z_I_D']:+.1f} | {r['ramp_mu_star']:.4f} ± {r['ramp_mu_star_err']:.4f} | "
                     f"{r['steady_mu_star']:.4f} ± {r['steady_mu_star_err']:.4f} | {r['z_mu_star']:+.1f} | "
                     f"{'quasi-steady' if ok else 'TOO FAST or not converged'} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    if bad:
        print(f"ramp_vs_steady.py: {len(bad)} of {len(a.steady)} steady files unreadable: "
              f"{' '.join(bad)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
