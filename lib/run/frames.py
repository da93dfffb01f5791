"""Frames of a run: the grains' configuration at regular times, to watch the flow afterwards.

A run with ``framesEvery`` > 0 (t0) keeps, every ``framesEvery``, the grain centres, velocities
and spins; the radii and species, which do not change, once. Pure numpy: the run's sampler
offers each sample to a :class:`FrameRecorder` (``due(t)`` decides, ``add`` packs), which is
saved in the run's checkpoints (:meth:`FrameRecorder.state`) and concluded into a
:class:`Frames` that lib.run.h5schema stores under ``/frames`` as float32, chunked and
gzip-compressed.

Units: lengths d_s, times t0 = sqrt(d_s/g), velocities sqrt(g d_s), spins 1/t0. x is stored
wrapped into the periodic cell, 0 <= x < L (a uniform precision of float32 whatever the run's
length), y above the bed reference.

>>> rec = FrameRecorder(every=1.0, sample_every=0.5)
>>> [t for t in (0.5, 1.0004, 1.5008, 2.0011, 2.5013, 3.0019) if rec.due(t) and rec.take(t)]
[0.5, 1.5008, 2.5013]
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["Frames", "FrameRecorder", "periodic_images", "mean_heights"]

@dataclasses.dataclass(frozen=True)
class Frames:
    """F frames of N grains.

    t : (F,) float, t0                  time of each frame
    pos : (F, N, 2) float32, d_s        centres (x wrapped into [0, L), y above the bed reference)
    vel : (F, N, 2) float32, sqrt(g d_s)   velocities (v_x, v_y)
    omega : (F, N) float32, 1/t0        spins about z
    radius : (N,) float32, d_s          radii
    large : (N,) bool                   True for a large grain
    length : float, d_s                 period L of the cell along x
    bed_x, bed_d : (n_bed,) float, d_s  bed disk centres along x (on y = -1/2) and diameters
    """

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    large: np.ndarray
    length: float
    bed_x: np.ndarray
    bed_d: np.ndarray

    def __post_init__(self):
        f, n = len(self.t), len(self.radius)
        for name, shape in (("pos", (f, n, 2)), ("vel", (f, n, 2)), ("omega", (f, n)),
                            ("large", (n,))):
            got = np.shape(getattr(self, name))
            if got != shape:
                raise ValueError(f"frames: {name} has shape {got}, expected {shape} "
                                 f"({f} frames of {n} grains)")
        if len(self.bed_x) != len(self.bed_d):
            raise ValueError(f"frames: bed_x ({len(self.bed_x)}) and bed_d ({len(self.bed_d)}) "
                             f"differ in length")

    @property
    def n_frames(self) -> int:
        return len(self.t)


class FrameRecorder:
    """The frames of a run while it runs: one every ``every`` (t0; 0 takes none) of the samples
    the run takes every ``sample_every`` (t0).

    A sample's time is a sum of time steps, a little after its nominal time and drifting away
    from it over a run, so a frame is due at the first sample at least ``every`` - half a
    sampling period after the last frame: one frame every ``every / sample_every`` samples.
    ``due(t)`` says whether the sample at ``t`` (t0) is a frame; ``add(snap)`` (a
    lib.physics.profiles.Snapshot, or anything with t, length, pos, vel, omega, radius, large) packs one;
    ``state()`` / :meth:`from_state` round-trip through a checkpoint's arrays; ``result(bed_x,
    bed_d)`` concludes (None without frames).
    """

    def __init__(self, every, sample_every):
        self.every, self.slack = float(every), 0.5 * float(sample_every)
        self.t, self.pos, self.vel, self.omega = [], [], [], []
        self.radius = self.large = None
        self.length = math.nan
        self.next_t = 0.0           # t0: the nominal time of the next frame

    def due(self, t) -> bool:
        return self.every > 0 and t >= self.next_t - self.slack

    def take(self, t):
        """Mark the frame at ``t`` (t0) as taken: the next is due ``every`` later. Returns True."""
        self.next_t = t + self.every
        return True

    def add(self, snap):
        """Pack the frame of ``snap`` (float32; x wrapped into [0, L)) and mark it taken."""
        n = len(snap.radius)
        if self.radius is None:
            self.radius = np.asarray(snap.radius, np.float32).copy()
            self.large = np.asarray(snap.large, bool).copy()
            self.length = float(snap.length)
        elif n != len(self.radius):
            raise ValueError(f"frames: a frame of {n} grains after frames of {len(self.radius)}")
        pos = np.array(snap.pos, float)
        pos[:, 0] = np.mod(pos[:, 0], self.length)
        self.t.append(float(snap.t))
        self.pos.append(pos.astype(np.float32))
        self.vel.append(np.asarray(snap.vel, np.float32))
        self.omega.append(np.asarray(snap.omega, np.float32))
        self.take(float(snap.t))

    def __len__(self):
        return len(self.t)

    def state(self) -> dict:
        """{name: array} for a checkpoint (empty without frames)."""
        if not self.t:
            return {}
        return dict(t=np.array(self.t, float), pos=np.stack(self.pos), vel=np.stack(self.vel),
                    omega=np.stack(self.omega), radius=self.radius, large=self.large,
                    length=np.array(self.length), next_t=np.array(self.next_t))

    @classmethod
    def from_state(cls, every, sample_every, state: dict) -> "FrameRecorder":
        """The recorder of a checkpoint's ``state()`` (an empty dict: no frames yet), taking
        frames every ``every`` from now on."""
        rec = cls(every, sample_every)
        if state:
            rec.t = [float(x) for x in state["t"]]
            rec.pos, rec.vel = list(state["pos"]), list(state["vel"])
            rec.omega = list(state["omega"])
            rec.radius = np.asarray(state["radius"], np.float32)
            rec.large = np.asarray(state["large"], bool)
            rec.length = float(state["length"])
            rec.next_t = float(state["next_t"])
        return rec

    def result(self, bed_x, bed_d) -> Frames | None:
        """The :class:`Frames` so far (with the bed, (n_bed,) d_s), None if none was taken."""
        if not self.t:
            return None
        return Frames(t=np.array(self.t, float), pos=np.stack(self.pos), vel=np.stack(self.vel),
                      omega=np.stack(self.omega), radius=self.radius, large=self.large,
                      length=self.length, bed_x=np.asarray(bed_x, float),
                      bed_d=np.asarray(bed_d, float))


def periodic_images(x, r, length):
    """The disks to draw in a periodic cell [0, L) so that one crossing an edge is drawn whole.

    x : (N,) float, d_s     centres along x (any real value; wrapped here)
    r : (N,) float, d_s     radii
    length : float, d_s     period L

    Returns (index (M,) int, x (M,) float): every disk once at its wrapped centre, and again at
    x + L or x - L when it overlaps the left or the right edge (M >= N); a drawing clipped to
    [0, L] then shows each disk whole, split across the two edges.

    >>> periodic_images(np.array([0.2, 5.0, 9.9]), np.array([0.5, 0.5, 0.5]), 10.0)
    (array([0, 1, 2, 0, 2]), array([ 0.2,  5. ,  9.9, 10.2, -0.1]))
    """
    x = np.mod(np.asarray(x, float), length)
    r = np.asarray(r, float)
    idx = np.arange(len(x))
    left, right = np.flatnonzero(x - r < 0), np.flatnonzero(x + r > length)
    return (np.concatenate([idx, left, right]),
            np.concatenate([x, x[left] + length, x[right] - length]))


def mean_heights(frames: Frames):
    """(y_large, y_small): (F,) float, d_s, the mean centre height of the large and of the small
    grains in each frame (NaN for a species absent), the record of segregation: the large
    grains rise, the small ones sink."""
    y = frames.pos[:, :, 1].astype(float)
    large = np.asarray(frames.large, bool)
    nan = np.full(frames.n_frames, np.nan)
    return (y[:, large].mean(axis=1) if large.any() else nan,
            y[:, ~large].mean(axis=1) if (~large).any() else nan)
