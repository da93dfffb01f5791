"""Momentum balance of the measured stress in a flowing layer (paper, eq. 3).

In a steady uniform flow the time-averaged stress must carry the weight of the material above:
P = rho g cos(theta) int_y nu dy' and tau = rho g sin(theta) int_y nu dy', so mu* = tan(theta).
With the consistent coarse-graining (lib.physics.cg) the weight is that of the centres on the stresses'
own kernel (lib.physics.rheology.weight_load), exact bin by bin up to sampling noise.
This checks the kinetic and the contact parts of the stress together, and the sign of tau
(tau = -sigma_xy, lib.physics.rheology.pressure_shear). Instantaneous contact stresses fluctuate
strongly and the whole profile moves together, so comparisons are made in block-averaging
standard errors (widened for the flow's correlation, lib.physics.profiles.widen_errors).

- a short flow (default suite, 15-35 s): a 10 d_s quasi-monodisperse layer at 21 deg, 100 t0
  averaged after 60 t0, sampled every 0.025 t0. Measured (seed 2): the mean of P - weight over
  the upper half is -0.2 of its error, of tau - weight over the layer 0.0; the same check on
  the stress without its kinetic part (about 4 % of P there) gives -4.5, with tau = +sigma_xy
  -86, so the test also asserts that both of these fail;
- a longer one (marker ``slow``, about 2 minutes): 300 t0 averaged.
"""
import numpy as np
import pytest

from lib.physics import cg, rheology
from lib.run import h5schema
from tests.conftest import SHORT_FLOW, run_yade

pytestmark = pytest.mark.yade

SHORT = SHORT_FLOW              # the session's shared run (tests/conftest.py: short_flow)
#: z-score (deviation over its error) beyond which the balance counts as broken
Z = 3.0


def test_short_flow_stress_carries_the_weight_and_would_catch_a_wrong_stress(short_flow):
    run = h5schema.read_run(short_flow)
    pr, theta = run.profiles, SHORT["theta"]
    h = run.attrs["H_measured"]
    inside = pr.edges[1:] <= h - 1                   # bins a grain diameter below the surface
    top = inside & (pr.y >= h / 2)                   # where the kinetic part is largest
    assert inside.sum() >= 8 and top.sum() >= 3
    assert np.all(np.diff(pr.vx[inside]) > 0)       # sheared, faster towards the surface
    # bin by bin (eq. 3), within Z standard errors, where the consistent fields' kernel clears
    # the bed (below, it also sees part of the bed's support: lib.physics.rheology.balance_bins)
    assert pr.weight is not None
    exact = inside & cg.clears_bed(pr.y, pr.cg_width)
    assert exact.sum() >= 5
    p, tau = rheology.pressure_shear(pr.sigma)
    p_w, tau_w = rheology.weight_load(pr, theta)
    p_err = pr.sigma_err[:, 1, 1]
    tau_err = np.hypot(pr.sigma_err[:, 0, 1], pr.sigma_err[:, 1, 0]) / 2
    assert np.all(np.abs(p - p_w)[exact] <= Z * p_err[exact])
    assert np.all(np.abs(tau - tau_w)[exact] <= Z * tau_err[exact])
    # averaged over bins, with the errors of that average from the blocks
    bal = rheology.momentum_balance(pr, theta, exact)
    assert abs(bal.dP) <= Z * bal.dP_err and abs(bal.dtau) <= Z * bal.dtau_err
    assert rheology.momentum_balance(pr, theta, top).dP == pytest.approx(0.0, abs=Z * bal.dP_err)
    # the same checks fail on a wrong stress: without its kinetic part, or with tau = +sigma_xy
    no_kin = rheology.momentum_balance(pr, theta, top, sigma=pr.sigma - pr.sigma_kin)
    assert no_kin.dP < -Z * no_kin.dP_err
    flipped = pr.sigma * np.array([[1, -1], [-1, 1]])
    wrong_sign = rheology.momentum_balance(pr, theta, exact, sigma=flipped)
    assert wrong_sign.dtau < -Z * wrong_sign.dtau_err


FLOW = dict(Sr=0, H=10, L=20, theta=21, kn=2e4, detectSteady=0, tEnd=400, tAvg=300, sampleEvery=0.1, seed=2)


@pytest.mark.slow
def test_steady_flow_stress_carries_the_weight(tmp_path):
    out = tmp_path / "flow.h5"
    res = run_yade("yade_scripts/chute.py", *[f"{k}={v}" for k, v in FLOW.items()], f"out={out}")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    run = h5schema.read_run(out)
    pr = run.profiles
    p, tau = rheology.pressure_shear(pr.sigma)
    p_w, tau_w = rheology.weight_load(pr, FLOW["theta"])
    bulk = (pr.y > 1) & (pr.y < run.attrs["H_measured"] - 2) & cg.clears_bed(pr.y, pr.cg_width)
    tol_p = np.maximum(0.02 * p_w, 3 * pr.sigma_err[:, 1, 1])
    assert np.all(np.abs(p - p_w)[bulk] <= tol_p[bulk])
    tol_t = np.maximum(0.02 * tau_w, 3 * np.hypot(pr.sigma_err[:, 0, 1], pr.sigma_err[:, 1, 0]) / 2)
    assert np.all(np.abs(tau - tau_w)[bulk] <= tol_t[bulk])
    mu = np.sum(tau[bulk]) / np.sum(p[bulk])
    assert mu == pytest.approx(np.tan(np.radians(FLOW["theta"])), rel=0.05)
    assert np.all(np.diff(pr.vx[bulk]) > 0)          # sheared, faster towards the surface
