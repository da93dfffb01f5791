"""Measure the restitution of head-on binary collisions in YADE with the chute's contact law.

    yade -n -x yade_scripts/restitution.py [e=0.1] [kn=1e5] [dtFrac=0.05] [Dr=3]

For each pair kind (small-small, small-large, large-large, grain-bed: a small grain onto a fixed
bed disk) it collides nominal disks (d = 1 and Dr) without gravity, once per entry phase (where
inside a time step the contact begins), and prints one line per kind:

    small-small 0.100003 std 0.00703 min 0.0880 max 0.1121 predicted 0.100000 phases 64

The first number is the measured restitution -u_out/u_in averaged over the phases; ``predicted``
is lib.physics.contact's discrete model of the same collision at the same dt (they agree to round-off).
"""
import os
import sys

# Under ``yade -x`` __file__ is /usr/bin/yade; the script path is sys.argv[0].
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(sys.argv[0]))))

from yade import O  # noqa: E402

from lib.physics import contact, params  # noqa: E402
from yade_scripts import build  # noqa: E402

ACCEPTED = ("e", "kn", "dtFrac", "Dr", "ktkn", "mu")
U0 = 1.0          # approach speed, sqrt(g d_s); e does not depend on it (linear law)
STEPS_BEFORE = 3  # free-flight steps before the first overlapping position


def measure(kind, cal, p, phase):
    """One collision; returns -u_out/u_in."""
    O.reset()
    O.dt = cal.dt
    mat = O.materials.append(build.material(cal, p["mu"]))
    d1 = 1.0
    d2 = p["Dr"] if kind in ("small-large", "large-large") else 1.0
    if kind == "large-large":
        d1 = p["Dr"]
    gap = (STEPS_BEFORE + phase) * U0 * cal.dt
    x2 = d1 / 2 + d2 / 2 + gap
    b1 = build.disk((0.0, 0.0), d1 / 2, O.materials[mat])
    b2 = build.disk((x2, 0.0), d2 / 2, O.materials[mat], fixed=(kind == "grain-bed"))
    i1, i2 = O.bodies.append([b1, b2])
    m1, m2 = contact.pair_masses(kind, p["Dr"])
    share1 = 1.0 if kind == "grain-bed" else m2 / (m1 + m2)   # zero total momentum
    O.bodies[i1].state.vel = (U0 * share1, 0, 0)
    O.bodies[i2].state.vel = (-U0 * (1 - share1), 0, 0)
    O.engines = build.engines((0, 0, 0), verlet_dist=0.05)
    touched = False
    for _ in range(100000):
        O.step()
        n = len([i for i in O.interactions if i.isReal])
        touched = touched or n > 0
        if touched and n == 0:
            break
    else:
        raise RuntimeError(f"{kind}: the collision did not end")
    u_out = O.bodies[i2].state.vel[0] - O.bodies[i1].state.vel[0]
    return u_out / U0


def main(argv):
    over = params.parse_cli(argv)
    extra = sorted(set(over) - set(ACCEPTED))
    if extra:
        raise params.ParamError(f"restitution.py accepts only {', '.join(ACCEPTED)}; got {', '.join(extra)}")
    p = params.validate(params.defaults(over))
    cal = contact.calibrate(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    print(f"# kn={cal.kn:g} cn={cal.cn:.6g} (paper zeta {cal.cn_paper:.6g}) t_c={cal.t_c:.6g} "
          f"dt={cal.dt:.6g} Dr={p['Dr']:g} target e={p['e']:g}")
    n = contact.N_PHASES
    for kind in contact.PAIR_KINDS:
        e = [measure(kind, cal, p, (i + 0.5) / n) for i in range(n)]
        mean = sum(e) / n
        std = (sum((x - mean) ** 2 for x in e) / n) ** 0.5
        print(f"{kind} {mean:.6f} std {std:.5f} min {min(e):.4f} max {max(e):.4f} "
              f"predicted {cal.e_mean[kind]:.6f} phases {n}", flush=True)


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except params.ParamError as err:
        print(f"restitution.py: refused: {err}", file=sys.stderr)
        sys.exit(2)
    sys.exit(0)
