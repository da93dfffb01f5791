"""Plot the profiles and time series of one chute run.

    python3 analysis/plot_run.py RUN.h5 [--out DIR]

Writes DIR/<run>-profiles.png (nu, nu_s, nu_l; v_x; D(y) eq. 4; P and tau against the weight of
the material above, eq. 3; mu* = tau/P against tan theta; I and I_D, eqs. 1 and 6) and
DIR/<run>-timeseries.png (mean v_x, kinetic energy, flow height, large grains' height, with the
averaging window shaded where it has samples). DIR defaults to the run file's directory. Error
bars are the block-averaging standard errors stored in the file. A file that is no readable
chute result is reported in one line (file and reason) and the others are plotted; the exit
status is then 1.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lib.run import inputs, summary  # noqa: E402
from lib.physics import rheology  # noqa: E402


def plot_profiles(run, path):
    a, pr = run.attrs, run.profiles
    y = pr.y
    h, _, central = rheology.central_part(pr)
    p, tau = rheology.pressure_shear(pr.sigma)
    p_err = pr.sigma_err[:, 1, 1]
    p_w, tau_w = rheology.weight_load(pr, a["theta"])
    d = rheology.mean_diameter(pr.nu_s, pr.nu_l, a["Dr"]) if a["Sr"] > 0 else np.ones_like(y)
    gd = rheology.shear_rate(y, pr.vx)
    with np.errstate(invalid="ignore", divide="ignore"):
        mu = tau / p
    fig, ax = plt.subplots(1, 6, figsize=(18, 5), sharey=True)
    ax[0].errorbar(pr.nu, y, xerr=pr.nu_err, label=r"$\nu$", color="k")
    ax[0].plot(pr.nu_s, y, label=r"$\nu_s$", color="tab:blue")
    ax[0].plot(pr.nu_l, y, label=r"$\nu_l$", color="tab:red")
    ax[0].set_xlabel("solid fraction")
    ax[0].legend()
    ax[1].errorbar(pr.vx, y, xerr=pr.vx_err, color="k")
    ax[1].set_xlabel(r"$v_x$ [$\sqrt{g d_s}$]")
    ax[2].plot(d, y, color="gray")
    ax[2].axvline(1, ls=":", color="k")
    ax[2].axvline(a["Dr"], ls=":", color="k")
    ax[2].set_xlabel(r"$\mathcal{D}$ (eq. 4)")
    ax[3].errorbar(p, y, xerr=p_err, label=r"$P=\sigma_{yy}$", color="k")
    ax[3].plot(p_w, y, "--", label=r"$g\cos\theta\int_y\nu$", color="tab:orange")
    ax[3].plot(tau, y, label=r"$\tau=-\sigma_{xy}$", color="tab:green")
    ax[3].plot(tau_w, y, "--", label=r"$g\sin\theta\int_y\nu$", color="tab:olive")
    ax[3].set_xlabel(r"stress [$\rho g d_s$]")
    ax[3].legend(fontsize=8)
    ax[4].plot(mu, y, color="k")
    ax[4].axvline(np.tan(np.radians(a["theta"])), ls="--", color="tab:orange",
                  label=r"$\tan\theta$")
    ax[4].set_xlim(0, 1)
    ax[4].set_xlabel(r"$\mu^*=\tau/P$")
    ax[4].legend()
    ax[5].plot(rheology.inertial_number(gd, 1.0, p), y, label="$I$ (eq. 1)", color="tab:blue")
    ax[5].plot(rheology.inertial_number(gd, d, p), y, label=r"$I_\mathcal{D}$ (eq. 6)", color="k")
    i_d = rheology.inertial_number(gd, d, p)
    core = (central if central.any() else np.ones(len(y), bool)) & np.isfinite(i_d)
    ax[5].set_xlim(0, min(1.0, 3 * np.nanmedian(i_d[core])) if core.any() else 1.0)
    ax[5].set_xlabel("inertial number")
    ax[5].legend()
    for x in ax:
        if np.isfinite(h):
            x.axhline(h, ls=":", color="gray")
        if central.any():                       # the central part's bounds
            for yy in (pr.edges[:-1][central][0], pr.edges[1:][central][-1]):
                x.axhline(yy, ls="-", lw=0.3, color="gray")
    ax[0].set_ylabel(r"$y$ [$d_s$] above the bed")
    fig.suptitle(_title(run) + f"; averaged over {pr.n_samples} samples, "
                 f"t = {pr.t_first:.0f}-{pr.t_last:.0f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def shaded_window(run):
    """(t_from, t_to) of the averaging window (lib.run.summary.averaging_window) where the time
    series has samples, or None: a run that failed before its window began has none."""
    t = run.timeseries["t"]
    if not len(t):
        return None
    lo, hi = summary.averaging_window(run.attrs, run.profiles)
    lo, hi = max(lo, t[0]), min(hi, t[-1])
    return (lo, hi) if hi > lo else None


def plot_timeseries(run, path):
    a, ts = run.attrs, run.timeseries
    t = ts["t"]
    window = shaded_window(run)
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for x, name, label in zip(ax, ("vx_mean", "ekin", "h_flow", "y_large"),
                              (r"mean $v_x$ [$\sqrt{gd_s}$]", r"$E_{kin}$ [$\rho g d_s^3$]",
                               r"$2\langle y\rangle$ [$d_s$]", r"$\langle y\rangle_{large}$ [$d_s$]")):
        if np.any(np.isfinite(ts[name])):
            x.plot(t, ts[name], color="k", lw=0.8)
        else:
            x.text(0.5, 0.5, "no large grains", transform=x.transAxes, ha="center")
        x.set_ylabel(label)
        if window is not None:
            x.axvspan(*window, color="tab:orange", alpha=0.15)
    ax[-1].set_xlabel(r"$t$ [$\sqrt{d_s/g}$]")
    fig.suptitle(_title(run) + f"\nstatus: {a['status']}; {a['steady']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _title(run):
    a = run.attrs
    return (f"Dr={a['Dr']:g} Sr={a['Sr']:g} theta={a['theta']:g} H={a['H']:g} "
            f"(measured {summary.of(run)['H_measured']:.1f}) kn={a['kn']:g} seed={a['seed']}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="HDF5 result files")
    ap.add_argument("--out", default=None, help="output directory (default: next to each run)")
    args = ap.parse_args(argv)
    bad = []
    for f in args.runs:
        try:
            run = inputs.read_run(f)
        except inputs.BadInput as err:
            print(inputs.report("plot_run.py", err), file=sys.stderr, flush=True)
            bad.append(f)
            continue
        out = args.out or os.path.dirname(os.path.abspath(f))
        os.makedirs(out, exist_ok=True)
        stem = os.path.join(out, os.path.basename(f)[:-3] if f.endswith(".h5") else os.path.basename(f))
        plot_timeseries(run, stem + "-timeseries.png")
        written = [stem + "-timeseries.png"]
        if run.profiles is not None:
            plot_profiles(run, stem + "-profiles.png")
            written.insert(0, stem + "-profiles.png")
        print("wrote " + " ".join(written))
    if bad:
        print(f"plot_run.py: {len(bad)} of {len(args.runs)} files not plotted: {' '.join(bad)}",
              file=sys.stderr)
        return inputs.EXIT_BAD_INPUT
    return 0


if __name__ == "__main__":
    sys.exit(main())
