#!/usr/bin/python3
"""Long-time comparison of runs of one scene that differ in one setting (benchmarks/dtlong.table).

    benchmarks/dtlong.py RUN.h5 ... [--skip 200] [--block 200] [--out FILE.md]

For each run: the mean of the time series of <v_x> after ``--skip`` t0 (the relaxation from
the common start state to the run's own settings), its standard error (block error of
``--block`` t0 blocks times lib.physics.stats.error_factor for the correlation between blocks), every
block's mean, and the profile averages <I_D>, <mu*> of the run's own averaging window
(lib.study.aggregate.summarise, errors widened). The first run is the reference: the others get their
deviation from it and its z = deviation / combined error. A deviation beyond 2 combined errors
over records many correlation times long is a bias of the setting, not noise.
"""
import argparse
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

from lib.study import aggregate, benchmark  # noqa: E402
from lib.run import h5schema  # noqa: E402
from lib.physics import stats  # noqa: E402


def record_mean(t, x, skip, block):
    """(mean, error, tau, block means) of ``x`` over t >= skip; ``block`` sets the block length
    (t0); the error is the block error times the correlation factor (lib.physics.stats.error_factor)."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    keep = (t >= skip) & np.isfinite(x)
    t, x = t[keep], x[keep]
    if len(t) < 16:
        raise ValueError(f"only {len(t)} samples after t = {skip}")
    dt = float(np.median(np.diff(t)))
    n_blocks = max(2, int((t[-1] - t[0] + dt) // block))
    means = stats.block_means(x, n_blocks)
    tau, factor = stats.error_factor(x, dt, n_blocks)
    return float(x.mean()), float(stats.block_error(means)) * factor, tau, means


def rows(paths, skip, block):
    out = []
    for path in paths:
        run = h5schema.read_run(path)
        ts = run.timeseries
        vx, vx_err, tau, means = record_mean(ts["t"], ts["vx_mean"], skip, block)
        s = aggregate.summarise(run)
        out.append(dict(name=os.path.basename(path)[:-3], dtFrac=run.attrs["dtFrac"],
                        kn=run.attrs["kn"], t_end=float(ts["t"][-1]), vx=vx, vx_err=vx_err,
                        tau=tau, blocks=means, I_D=s["I_D"], I_D_err=s["I_D_err"],
                        mu=s["mu_star"], mu_err=s["mu_star_err"],
                        wall=float(run.attrs.get("wall_time", math.nan))))
    ref = out[0]
    for r in out:
        for q in ("vx", "I_D", "mu"):
            dev, noise = benchmark.scalar_deviation(r[q], r[f"{q}_err"], ref[q], ref[f"{q}_err"])
            r[f"dev_{q}"] = dev
            r[f"z_{q}"] = dev / noise if r is not ref and noise > 0 else math.nan
    return out


def markdown(table, skip, block):
    lines = [f"Mean velocity from the time series after t = {skip:g} t0 (errors: {block:g} t0 "
             "blocks, widened for correlation); <I_D>, <mu*> from each run's averaging window. "
             f"Reference: `{table[0]['name']}`.", "",
             "| run | dtFrac | kn | t_end | <v_x> | dev % (z) | tau_vx (t0) | <I_D> | dev % (z) "
             "| <mu*> | dev % (z) | block means of v_x |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        def dev(q):
            return "-" if not math.isfinite(r[f"z_{q}"]) else \
                f"{100 * r[f'dev_{q}']:+.2f} ({r[f'z_{q}']:+.1f})"
        lines.append(f"| {r['name']} | {r['dtFrac']:g} | {r['kn']:g} | {r['t_end']:.0f} | "
                     f"{r['vx']:.3f} +- {r['vx_err']:.3f} | {dev('vx')} | {r['tau']:.0f} | "
                     f"{r['I_D']:.4f} +- {r['I_D_err']:.4f} | {dev('I_D')} | "
                     f"{r['mu']:.4f} +- {r['mu_err']:.4f} | {dev('mu')} | "
                     + " ".join(f"{b:.2f}" for b in r["blocks"]) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--skip", type=float, default=200.0, help="relaxation left out (t0)")
    ap.add_argument("--block", type=float, default=200.0, help="block length (t0)")
    ap.add_argument("--out", help="write the markdown table here")
    a = ap.parse_args(argv)
    text = markdown(rows(a.runs, a.skip, a.block), a.skip, a.block)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
