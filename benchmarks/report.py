#!/usr/bin/python3
"""Cost-versus-error report of benchmark sweeps: a CSV, a Markdown table and a chart.

    benchmarks/report.py --scene mono:REF.h5:DIR [--scene bi:REF.h5:DIR ...] --out DIR

For each scene every complete result in DIR (``*.h5``, not the reference) is compared with the
scene's reference by lib.study.benchmark.compare: relative deviations of <v_x>, nu_bulk, <I_D>, <mu*>
with their noise, and L2 distances of v_x(y) and D(y). Cost is wall seconds per simulated t0
(the runs of one sweep all simulate the same scene) and particle-steps per second; the machine
is shared, so read wall times as ratios within one sweep. Writes OUT/benchmark.csv,
OUT/benchmark.md and OUT/benchmark.png (per scene: |deviation| of <v_x> and <I_D> against
wall time per t0, error bars = noise, the 2 % target as a line). The last column is the
halves test of each run's own window ('not steady': still relaxing, so its deviation is a lower
bound); runs that stopped are listed with their reason.
"""
import argparse
import csv
import glob
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from lib.study import benchmark  # noqa: E402
from lib.run import h5schema  # noqa: E402

PARAMS = ("kn", "dtFrac", "verletDist", "sampleEvery", "tAvg", "L")
TARGET = 0.02


def rows_of(scene, ref_path, run_dir):
    ref = h5schema.read_run(ref_path)
    rows = [dict(scene=scene, run="reference", **{k: ref.attrs[k] for k in PARAMS},
                 **benchmark.compare(ref, ref))]
    for path in sorted(glob.glob(os.path.join(run_dir, "*.h5"))):
        if os.path.samefile(path, ref_path):
            continue
        run = h5schema.read_run(path)
        row = dict(scene=scene, run=os.path.basename(path)[:-3], **{k: run.attrs[k] for k in PARAMS},
                   steady=run.attrs.get("steady", "?"), status=run.attrs["status"])
        if run.attrs.get("status") != "complete":
            row.update({k: math.nan for k in rows[0] if k not in row}, bias="", max_dev=math.nan)
            row.update(wall_time=float(run.attrs.get("wall_time", math.nan)),
                       t_reached=float(run.attrs.get("t_reached", math.nan)),
                       particle_steps_per_s=float(run.attrs.get("particle_steps_per_s", math.nan)))
        else:
            row.update(benchmark.compare(run, ref))
        rows.append(row)
    rows[0].update(steady=ref.attrs.get("steady", "?"), status=ref.attrs["status"])
    for r in rows:
        r["wall_per_t0"] = r["wall_time"] / r["t_reached"]
    return rows


def pct(dev, noise):
    if not math.isfinite(dev):
        return "–"
    return f"{100 * dev:+.2f} ± {100 * noise:.2f}"


def markdown(rows):
    head = ("| scene | run | kn | dtFrac | wall s/t0 | particle-steps/s | ⟨v_x⟩ % | ⟨I_𝒟⟩ % | "
            "ν % | ⟨μ*⟩ % | L2 v_x(y) % | L2 𝒟(y) % | beyond 2σ | window |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        if r["status"] != "complete":
            out.append(f"| {r['scene']} | {r['run']} | {r['kn']:g} | {r['dtFrac']:g} | – | – | "
                       f"{r['status']} |" + " – |" * 7)
            continue
        out.append(
            f"| {r['scene']} | {r['run']} | {r['kn']:g} | {r['dtFrac']:g} | {r['wall_per_t0']:.3g} | "
            f"{r['particle_steps_per_s']:.3g} | {pct(r['dev_vx_mean'], r['noise_vx_mean'])} | "
            f"{pct(r['dev_I_D'], r['noise_I_D'])} | {pct(r['dev_nu_bulk'], r['noise_nu_bulk'])} | "
            f"{pct(r['dev_mu_star'], r['noise_mu_star'])} | "
            f"{100 * r['l2_vx']:.2f} (noise {100 * r['l2_vx_noise']:.2f}) | "
            f"{100 * r['l2_D']:.2f} (noise {100 * r['l2_D_noise']:.2f}) | {r['bias'] or '–'} | "
            f"{r['steady']} |")
    return "\n".join(out) + "\n"


def chart(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(6 * len(scenes), 4.5), squeeze=False)
    for ax, scene in zip(axes[0], scenes):
        sel = [r for r in rows if r["scene"] == scene and r["run"] != "reference"
               and r["status"] == "complete"]
        for q, marker, label in (("vx_mean", "o", "<v_x>"), ("I_D", "s", "<I_D>")):
            x = [r["wall_per_t0"] for r in sel]
            y = [max(abs(r[f"dev_{q}"]), 1e-4) for r in sel]
            e = [r[f"noise_{q}"] for r in sel]
            ax.errorbar(x, y, yerr=e, fmt=marker, capsize=3, label=label, alpha=0.8)
        for r in sel:
            ax.annotate(r["run"].split("-", 1)[-1], (r["wall_per_t0"], max(abs(r["dev_vx_mean"]), 1e-4)),
                        fontsize=7, xytext=(3, 3), textcoords="offset points")
        ax.axhline(TARGET, color="k", lw=0.8, ls="--", label="2 % target")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time per simulated t0 (s, one core)")
        ax.set_ylabel("|relative deviation from the reference|")
        ax.set_title(scene)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", action="append", required=True, help="NAME:REF.h5:DIR")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    rows = []
    for spec in a.scene:
        try:
            name, ref, run_dir = spec.split(":")
        except ValueError:
            sys.exit(f"report: --scene {spec!r} is not NAME:REF.h5:DIR")
        rows += rows_of(name, ref, run_dir)
    os.makedirs(a.out, exist_ok=True)
    cols = list(dict.fromkeys(k for r in rows for k in r))
    with open(os.path.join(a.out, "benchmark.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    with open(os.path.join(a.out, "benchmark.md"), "w") as f:
        f.write(markdown(rows))
    chart(rows, os.path.join(a.out, "benchmark.png"))
    print(markdown(rows))
    print(f"report: {len(rows)} rows -> {a.out}/benchmark.{{csv,md,png}}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
