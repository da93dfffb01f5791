"""The cost model of a chute job: grains x time steps / rate, the core-seconds a job at its cap
costs (or a result stands for), calibrated on the speed the committed runs reached.

Every estimate of the study uses it: campaigns/estimate, the SLURM time limits, a sitting's
deadline (lib.campaigns), the study's cost tables and a catalogue entry's work
(lib.study.catalogue).
"""
from __future__ import annotations

import math
import os

__all__ = ["RATE", "COMMITTED", "job_cost", "ramp_cost", "measured_rate", "calibrated_rate",
           "work_seconds"]

#: particle-steps per second of one core (3.0e6: measured at the default contacts and step on
#: the development machine with the other core busy, single-threaded YADE 2023.02a, including
#: sampling: 2.9e6 for 1508 grains, 3.2e6 for 801; benchmarks/mono.table and bi.table, rows
#: kn1e5-dt0.1)
RATE = 3.0e6

#: the committed results whose measured speed calibrates the cost model of campaigns/estimate
#: and of the SLURM time limits (:func:`calibrated_rate`): the paper's runs, campaigns/keep
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COMMITTED = os.path.join(_ROOT, "campaigns", "results", "paper")


def job_cost(p, rate=RATE):
    """(grains, time steps, seconds on one core) of a chute job with validated parameters ``p``
    run to its tEnd cap (detectSteady=1 runs usually stop earlier): N * tEnd / dt / rate, dt
    from the calibration (lib.physics.contact), ``rate`` in particle-steps per second."""
    from lib.physics import contact, scene
    n_s, n_l = scene.grain_counts(p["Dr"], p["Sr"], p["H"], p["L"], p["poly"])
    cal = contact.checked_calibration(p["e"], p["kn"], p["ktkn"], p["dtFrac"], p["Dr"])
    steps = p["tEnd"] / cal.dt
    return n_s + n_l, steps, (n_s + n_l) * steps / rate


def ramp_cost(p, rate_deg, theta_end, rate=RATE):
    """Seconds on one core of a theta ramp (yade_scripts/ramp.py) from the final state of the
    chute job ``p`` at ``rate_deg`` deg/t0 to ``theta_end`` deg: the same grains and step over
    |theta_end - theta| / |rate_deg| t0."""
    n, steps, sec = job_cost(p, rate)
    return sec * abs(theta_end - p["theta"]) / abs(rate_deg) / p["tEnd"]


def measured_rate(rates):
    """The median of measured particle-steps per second ``rates`` (1/s; NaN and non-positive
    values left out), or None if none is usable: robust to the few runs that shared their core
    with more than one other job."""
    import numpy as np
    x = np.asarray([float(r) for r in rates], dtype=float)
    x = x[np.isfinite(x) & (x > 0)]
    return float(np.median(x)) if x.size else None


_CALIBRATED = {}


def calibrated_rate(folder=COMMITTED, attrs=None):
    """Particle-steps per second of one core that the runs in ``folder`` actually reached:
    :func:`measured_rate` of the ``particle_steps_per_s`` attribute (grains x time steps / wall
    s since a run's last start, lib.run.runfiles) of every complete chute result there (the
    committed results by default: 82 runs, median 2.35e6, against the unloaded 3.0e6 of
    :data:`RATE`: they ran two at a time on a 2-core machine doing other work). :data:`RATE`
    if the folder has none. Read once per folder and process; ``attrs``, the root attributes
    of the folder's chute results (``*.h5`` directly in it) if a caller has read them already
    (lib.study.catalogue.read), spares reading them again."""
    if folder not in _CALIBRATED:
        if attrs is None:
            attrs = _rate_attrs(folder)
        rates = [a.get("particle_steps_per_s") for a in attrs if a.get("status") == "complete"]
        _CALIBRATED[folder] = measured_rate(r for r in rates if r is not None) or RATE
    return _CALIBRATED[folder]


def _rate_attrs(folder):
    """[{status, particle_steps_per_s}] of the ``*.h5`` directly in ``folder``: two root
    attributes only (lib.run.h5schema names them); files that cannot be opened are left out
    (a temporary, a damaged file)."""
    import glob
    import h5py
    out = []
    for path in sorted(glob.glob(os.path.join(folder, "*.h5"))):
        try:
            with h5py.File(path, "r") as f:
                status = f.attrs.get("status")
                rate = f.attrs.get("particle_steps_per_s")
        except OSError:
            continue
        out.append({"status": status.decode() if isinstance(status, bytes) else status,
                    "particle_steps_per_s": rate})
    return out


def work_seconds(attrs, rate=None):
    """Core-seconds of work the chute result with root attributes ``attrs`` stands for: the
    :func:`job_cost` of its job run to the time it reached (``t_reached``, t0), at ``rate``
    (the calibrated rate by default): what running it again costs at that rate, whatever
    machine ran it. NaN if the attributes lack what the model needs."""
    from lib.physics import params
    try:
        p = params.defaults({s.name: attrs[s.name] for s in params.SPEC if s.name in attrs})
        p["tEnd"] = float(attrs["t_reached"])
        return job_cost(p, rate or calibrated_rate())[2]
    except (KeyError, ValueError, TypeError, params.ParamError):
        return math.nan
