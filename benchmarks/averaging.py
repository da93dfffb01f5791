#!/usr/bin/python3
"""Error against averaging time, from one long run: cut its window into sub-windows.

    benchmarks/averaging.py LONG.h5 REF.h5 [--counts 2,4,8,16] [--out FILE.md]

LONG.h5 is a run at the settings under test with a long averaging window and many blocks
(nBlocks); every disjoint sub-window of ``count`` consecutive blocks is treated as a run that
averaged only that long (lib.study.benchmark.sub_window) and compared with REF.h5. For each length
the table gives the root-mean-square deviation of <v_x> and <I_D> over the sub-windows (the
error a run of that length actually makes, bias and noise together) next to the mean noise
the sub-windows state of themselves (block errors): if the two agree, the error bars of a
short run can be trusted.
"""
import argparse
import math
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

import numpy as np  # noqa: E402

from lib.study import benchmark  # noqa: E402
from lib.run import h5schema  # noqa: E402
from lib.physics.stats import block_error  # noqa: E402


def table(long_run, ref, counts):
    """Rows: count, t_avg (t0), number of sub-windows, rms and stated noise of each quantity."""
    n_blocks = len(long_run.profiles.blocks["nu"])
    span = (long_run.profiles.t_last - long_run.profiles.t_first) / n_blocks
    rows = []
    for count in counts:
        if count > n_blocks:
            continue
        devs = [benchmark.compare(benchmark.sub_window(long_run, first, count), ref)
                for first in range(0, n_blocks - count + 1, count)]
        row = dict(count=count, t_avg=count * span, n_windows=len(devs))
        for q in ("vx_mean", "I_D", "mu_star"):
            d = np.array([x[f"dev_{q}"] for x in devs])
            row[f"rms_{q}"] = float(np.sqrt(np.nanmean(d ** 2)))
            row[f"mean_{q}"] = float(np.nanmean(d))
            # error of the mean deviation (the bias of these settings), from the sub-windows
            row[f"bias_err_{q}"] = (float(block_error(d)) if len(d) >= 2 else math.nan)
            row[f"noise_{q}"] = float(np.nanmean([x[f"noise_{q}"] for x in devs]))
        rows.append(row)
    return rows


def markdown(rows):
    out = ["| t_avg (t0) | windows | ⟨v_x⟩ rms dev % | stated noise % | ⟨I_𝒟⟩ rms dev % | stated noise % "
           "| ⟨μ*⟩ rms dev % | stated noise % |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['t_avg']:.0f} | {r['n_windows']} | {100 * r['rms_vx_mean']:.2f} | "
                   f"{100 * r['noise_vx_mean']:.2f} | {100 * r['rms_I_D']:.2f} | "
                   f"{100 * r['noise_I_D']:.2f} | {100 * r['rms_mu_star']:.2f} | "
                   f"{100 * r['noise_mu_star']:.2f} |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("long")
    ap.add_argument("ref")
    ap.add_argument("--counts", default="2,4,8,16,32")
    ap.add_argument("--out")
    a = ap.parse_args(argv)
    rows = table(h5schema.read_run(a.long), h5schema.read_run(a.ref),
                 [int(c) for c in a.counts.split(",")])
    text = markdown(rows)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
