"""Check one run against the physics it must satisfy and print what a closing note reports.

    python3 analysis/check_run.py RUN.h5 [--bins 5:25]

- plateau of the mean velocity: mean v_x over the averaging window with its block error, and
  its drift between the window's halves;
- bulk solid fraction and measured height;
- momentum balance of a steady uniform flow (eq. 3): P = sigma_yy against g cos(theta)
  int_y nu dy', and tau / P against tan(theta), per bin with block errors; the largest relative
  deviation over the bulk bins (default: the central part, lib.physics.rheology.central_part);
- v_x(y), D(y) (eq. 4), I(y), I_D(y) per bin; the flow summary (lib.physics.rheology.flow_point);
- cost: wall time, steps and particle-steps per second.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from lib.study import aggregate  # noqa: E402
from lib.run import inputs, summary  # noqa: E402
from lib.physics import rheology  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("--bins", default=None, help="bulk range lo:hi in d_s (default: the central part)")
    a = ap.parse_args(argv)
    try:
        run = inputs.read_run(a.run)
    except inputs.BadInput as err:
        print(inputs.report("check_run.py", err), file=sys.stderr)
        return inputs.EXIT_BAD_INPUT
    at, pr, ts = run.attrs, run.profiles, run.timeseries
    print(f"{a.run}: status {at['status']}, {at['steady']}; Dr={at['Dr']:g} Sr={at['Sr']:g} "
          f"theta={at['theta']:g} H={at['H']:g} kn={at['kn']:g} dtFrac={at['dtFrac']:g}")
    t_from = summary.averaging_window(at)[0]
    row = aggregate.summarise(run)
    print(f"mean v_x over t >= {t_from:g}: {row['vx_mean']:.4f} +- {row['vx_mean_err']:.4f} "
          f"(drift between halves {at.get('vx_drift', np.nan):.3%}); "
          + ", ".join(f"t={ts['t'][k]:.0f}: {ts['vx_mean'][k]:.3f}"
                      for k in np.linspace(0, len(ts["t"]) - 1, 9).astype(int)))
    h, nu_b = rheology.flow_height(pr.edges, pr.nu)
    print(f"H_measured={h:.2f} d_s, nu_bulk={nu_b:.4f}, overlaps: max {at.get('overlap_max', np.nan):.2e} "
          f"(averaging window {at.get('overlap_max_avg', np.nan):.2e}), mean {at.get('overlap_mean', np.nan):.2e}")
    p, tau = rheology.pressure_shear(pr.sigma)
    p_w, _ = rheology.weight_load(pr, at["theta"])
    p_err = pr.sigma_err[:, 1, 1]
    tau_err = 0.5 * np.hypot(pr.sigma_err[:, 0, 1], pr.sigma_err[:, 1, 0])
    loc = rheology.local_rheology(pr.y, pr.nu_s, pr.nu_l, pr.vx, pr.sigma, at["Dr"])
    mu_t = np.tan(np.radians(at["theta"]))
    print(f"{'y':>5} {'nu':>6} {'vx':>8} {'+-':>6} {'P':>8} {'+-':>6} {'weight':>8} {'P/w-1':>7} "
          f"{'tau/P':>6} {'tan':>6} {'D':>5} {'I':>6} {'I_D':>6}")
    for k, y in enumerate(pr.y):
        rel = p[k] / p_w[k] - 1 if p_w[k] > 0 else np.nan
        print(f"{y:5.1f} {pr.nu[k]:6.3f} {pr.vx[k]:8.3f} {pr.vx_err[k]:6.3f} {p[k]:8.3f} "
              f"{p_err[k]:6.3f} {p_w[k]:8.3f} {rel:+7.3f} {loc['mu'][k]:6.3f} {mu_t:6.3f} "
              f"{loc['D'][k]:5.2f} {loc['I'][k]:6.3f} {loc['I_D'][k]:6.3f}")
    if a.bins is None:
        bulk = rheology.central_part(pr)[2]
        lo, hi = pr.y[bulk].min(), pr.y[bulk].max()
    else:
        lo, hi = map(float, a.bins.split(":"))
        bulk = (pr.y >= lo) & (pr.y <= hi)
    dev = p[bulk] / p_w[bulk] - 1
    sig = (p[bulk] - p_w[bulk]) / p_err[bulk]
    mu_bulk = np.sum(tau[bulk]) / np.sum(p[bulk])
    mu_err = np.sqrt(np.sum(tau_err[bulk] ** 2)) / np.sum(p[bulk])
    print(f"bulk {lo:g} <= y <= {hi:g} ({bulk.sum()} bins): P/weight - 1 in "
          f"[{dev.min():+.4f}, {dev.max():+.4f}], mean {dev.mean():+.4f}; "
          f"(P - weight)/err in [{sig.min():+.1f}, {sig.max():+.1f}]")
    print(f"sum tau / sum P over the bulk = {mu_bulk:.4f} +- {mu_err:.4f} vs tan(theta) = {mu_t:.4f}"
          f" ({mu_bulk / mu_t - 1:+.3%})")
    fp = rheology.flow_point(pr, at["Dr"])
    print(f"flow point: <I_D>={fp.I_D:.4f} +- {fp.I_D_err:.4f}, <mu*>={fp.mu:.4f} +- {fp.mu_err:.4f}"
          f", <I>={fp.I:.4f}, <D>={fp.D:.3f} over {fp.n_central} central bins")
    n = at.get('N_s', 0) + at.get('N_l', 0)
    print(f"cost: wall {at['wall_time']:.0f} s, {at['steps']} steps, N={n or '?'}, "
          f"{at['particle_steps_per_s']:.3g} particle-steps/s")


if __name__ == "__main__":
    sys.exit(main())
