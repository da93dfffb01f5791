"""Check one run against the physics it must satisfy and print what a closing note reports.

    python3 analysis/check_run.py RUN.h5 [--bins 5:25]

- plateau of the mean velocity: mean v_x over the averaging window with its block error, and
  its drift between the window's halves;
- bulk solid fraction and measured height;
- momentum balance of a steady uniform flow (eq. 3, lib.physics.rheology.momentum_balance): P
  against the weight above, per bin, and over the bulk bins (default: those of claim iv,
  lib.physics.rheology.balance_bins) the range of P/weight - 1, the mean deviations of P and
  tau with block errors, and sum tau / sum P against tan(theta);
- v_x(y), D(y) (eq. 4), I(y), I_D(y) per bin; the flow summary with the error model every
  reader applies (lib.run.summary.of);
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
    p, _ = rheology.pressure_shear(pr.sigma)
    p_w, _ = rheology.weight_load(pr, at["theta"])
    p_err = pr.sigma_err[:, 1, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        every = rheology.momentum_balance(pr, at["theta"], np.ones(len(pr.y), bool))
    loc = rheology.local_rheology(pr.y, pr.nu_s, pr.nu_l, pr.vx, pr.sigma, at["Dr"])
    mu_t = every.tan_theta
    print(f"{'y':>5} {'nu':>6} {'vx':>8} {'+-':>6} {'P':>8} {'+-':>6} {'weight':>8} {'P/w-1':>7} "
          f"{'tau/P':>6} {'tan':>6} {'D':>5} {'I':>6} {'I_D':>6}")
    for k, y in enumerate(pr.y):
        rel = every.rel[k] if p_w[k] > 0 else np.nan
        print(f"{y:5.1f} {pr.nu[k]:6.3f} {pr.vx[k]:8.3f} {pr.vx_err[k]:6.3f} {p[k]:8.3f} "
              f"{p_err[k]:6.3f} {p_w[k]:8.3f} {rel:+7.3f} {loc['mu'][k]:6.3f} {mu_t:6.3f} "
              f"{loc['D'][k]:5.2f} {loc['I'][k]:6.3f} {loc['I_D'][k]:6.3f}")
    if a.bins is None:
        bulk = rheology.balance_bins(pr)
        lo, hi = pr.y[bulk].min(), pr.y[bulk].max()
    else:
        lo, hi = map(float, a.bins.split(":"))
        bulk = (pr.y >= lo) & (pr.y <= hi)
    bal = rheology.momentum_balance(pr, at["theta"], bulk)
    print(f"bulk {lo:g} <= y <= {hi:g} ({bal.n} bins): P/weight - 1 in "
          f"[{bal.rel.min():+.4f}, {bal.rel.max():+.4f}], mean {bal.rel.mean():+.4f}; "
          f"mean P - weight = {bal.dP:+.4f} +- {bal.dP_err:.4f}, "
          f"mean tau - weight = {bal.dtau:+.4f} +- {bal.dtau_err:.4f} (rho g d_s)")
    print(f"sum tau / sum P over the bulk = {bal.mu:.4f} +- {bal.mu_err:.4f} vs tan(theta) = "
          f"{bal.tan_theta:.4f} ({bal.mu / bal.tan_theta - 1:+.3%})")
    s = summary.of(run)
    print(f"flow summary: <I_D>={s['I_D']:.4f} +- {s['I_D_err']:.4f}, <mu*>={s['mu_star']:.4f} "
          f"+- {s['mu_star_err']:.4f}, <I>={s['I']:.4f}, <D>={s['D_central']:.3f} over "
          f"{int(s['n_central'])} central bins")
    n = at.get('N_s', 0) + at.get('N_l', 0)
    print(f"cost: wall {at['wall_time']:.0f} s, {at['steps']} steps, N={n or '?'}, "
          f"{at['particle_steps_per_s']:.3g} particle-steps/s")


if __name__ == "__main__":
    sys.exit(main())
