"""Overlay several runs of one scene that differ in their start or one setting.

    python3 analysis/compare_runs.py A.h5 B.h5 ... --out DIR [--labels a,b,...] [--name NAME]

Writes DIR/NAME.png (time series of the mean v_x and of the large grains' mass centre, with each
run's averaging window marked; profiles v_x(y), D(y) of eq. 4 and I_D(y) of eq. 6 with error
bars) and DIR/NAME.md: one row per run with status, steady state, when the detector found it (t_steady),
the averaging window, and
<v_x>, <I_D>, <mu*>, <I> and the central <D> (lib.study.aggregate.summarise, the honest errors of lib.physics.errors), their deviation
from the first run in its combined errors (z), and the large grains' mean height over the
averaging window. The question it answers: do two starts (a random and a layered deposit, say)
end in the same steady state, and how long did each take to get there?
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lib.study import aggregate, benchmark  # noqa: E402
from lib.run import inputs, summary  # noqa: E402
from lib.physics import rheology  # noqa: E402

QUANTITIES = (("vx_mean", "<v_x>"), ("I_D", "<I_D>"), ("mu_star", "<mu*>"), ("I", "<I>"),
              ("D_central", "<D> (central part)"))


def averaging_window(a):
    """(t_from, t_to) of a run's averaging window (t0): lib.run.summary.averaging_window."""
    return summary.averaging_window(a)


def summary_rows(runs, labels):
    rows = []
    for run, label in zip(runs, labels):
        s = aggregate.summarise(run, label)
        t0, t1 = averaging_window(run.attrs)
        t, yl = run.timeseries["t"], run.timeseries["y_large"]
        sel = (t >= t0) & (t <= t1) & np.isfinite(yl)
        s["y_large_avg"] = float(np.mean(yl[sel])) if sel.any() else math.nan
        s["t_from"], s["t_to"] = t0, t1
        rows.append(s)
    ref = rows[0]
    for r in rows[1:]:
        for q, _ in QUANTITIES:
            dev, noise = benchmark.scalar_deviation(r[q], r[f"{q}_err"], ref[q], ref[f"{q}_err"])
            r[f"z_{q}"] = dev / noise if noise > 0 else math.nan
    return rows


def markdown(rows):
    head = ("| run | status | steady | steady from (t0) | averaged (t0) | " + " | ".join(n for _, n in QUANTITIES)
            + " | y_large (d_s) |")
    out = [head, "|" + "---|" * (6 + len(QUANTITIES))]
    for r in rows:
        cells = []
        for q, _ in QUANTITIES:
            z = r.get(f"z_{q}")
            zt = "" if z is None or not math.isfinite(z) else f" (z {z:+.1f})"
            cells.append(f"{r[q]:.4g} +- {r[q + '_err']:.2g}{zt}")
        out.append(f"| {r['name']} | {r['status']} | {r['steady']} | {r['t_steady']:.0f} | "
                   f"{r['t_from']:.0f}-{r['t_to']:.0f} | "
                   + " | ".join(cells) + f" | {r['y_large_avg']:.2f} |")
    return "\n".join(out) + "\n"


def plot(runs, labels, path):
    fig = plt.figure(figsize=(15, 7))
    grid = fig.add_gridspec(2, 4)
    ax_v, ax_y = fig.add_subplot(grid[0, :2]), fig.add_subplot(grid[1, :2])
    ax_vx = fig.add_subplot(grid[:, 2])
    ax_d = fig.add_subplot(grid[0, 3])
    ax_i = fig.add_subplot(grid[1, 3])
    for k, (run, label) in enumerate(zip(runs, labels)):
        color = f"C{k}"
        a, ts, pr = run.attrs, run.timeseries, run.profiles
        t0, t1 = averaging_window(a)
        ax_v.plot(ts["t"], ts["vx_mean"], color=color, lw=0.7, label=label)
        ax_y.plot(ts["t"], ts["y_large"], color=color, lw=0.7)
        for x in (ax_v, ax_y):
            x.axvspan(t0, t1, color=color, alpha=0.08)
        if pr is None:
            continue
        ax_vx.errorbar(pr.vx, pr.y, xerr=pr.vx_err, color=color, lw=0.8, label=label)
        loc = rheology.local_rheology(pr.y, pr.nu_s, pr.nu_l, pr.vx, pr.sigma, a["Dr"])
        ax_d.plot(pr.y, loc["D"], color=color, lw=0.8)
        core = rheology.central_part(pr)[2]
        ax_i.plot(pr.y[core], loc["I_D"][core], color=color, lw=0.8)
    ax_v.set_ylabel(r"mean $v_x$ [$\sqrt{g d_s}$]")
    ax_v.legend(fontsize=8)
    ax_y.set_ylabel(r"$\langle y\rangle_{large}$ [$d_s$]")
    ax_y.set_xlabel(r"$t$ [$t_0$] (shaded: averaging windows)")
    ax_vx.set_xlabel(r"$v_x$ [$\sqrt{g d_s}$]")
    ax_vx.set_ylabel(r"$y$ [$d_s$]")
    ax_d.set_ylabel(r"$\mathcal{D}(y)$ (eq. 4)")
    ax_i.set_ylabel(r"$I_\mathcal{D}(y)$ (eq. 6), central part")
    ax_i.set_xlabel(r"$y$ [$d_s$]")
    a = runs[0].attrs
    fig.suptitle(f"Dr={a['Dr']:g} Sr={a['Sr']:g} theta={a['theta']:g} H={a['H']:g}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--labels", help="comma-separated, one per run (default: file names)")
    ap.add_argument("--name", default="compare")
    a = ap.parse_args(argv)
    labels = a.labels.split(",") if a.labels else [os.path.basename(r)[:-3] for r in a.runs]
    if len(labels) != len(a.runs):
        ap.error(f"{len(labels)} labels for {len(a.runs)} runs")
    runs, bad = [], []
    for r in a.runs:
        try:
            runs.append(inputs.read_run(r))
        except inputs.BadInput as err:
            print(inputs.report("compare_runs.py", err), file=sys.stderr)
            bad.append(r)
    if bad:
        return inputs.EXIT_BAD_INPUT
    os.makedirs(a.out, exist_ok=True)
    plot(runs, labels, os.path.join(a.out, a.name + ".png"))
    text = markdown(summary_rows(runs, labels))
    with open(os.path.join(a.out, a.name + ".md"), "w") as f:
        f.write(text)
    print(text)
    print(f"wrote {os.path.join(a.out, a.name)}.png and .md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
