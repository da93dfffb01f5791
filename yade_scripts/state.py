"""The one place where YADE's scene is read: copy it into a lib.physics.profiles.Snapshot.

Bodies are told apart by ``groupMask``: small grains SMALL, large grains LARGE, bed disks BED.
All three share bit 1, because YADE's collider only pairs bodies whose masks share a bit.
"""
import gzip

import numpy as np
from yade import O

from lib.physics.profiles import Snapshot
from lib.physics.scene import Bed, Grains, Start

SMALL, LARGE, BED = 1 | 2, 1 | 4, 1 | 8


def grain_ids():
    """(ids, large) of the flowing grains, in id order: (N,) int and (N,) bool."""
    ids, large = [], []
    for b in O.bodies:
        if b is not None and b.groupMask in (SMALL, LARGE):
            ids.append(b.id)
            large.append(b.groupMask == LARGE)
    return np.array(ids, int), np.array(large, bool)


def read_state(ids, large):
    """Copy the current scene into a Snapshot (reduced units; see lib.physics.profiles.Snapshot).

    ids, large : from :func:`grain_ids`. Only real interactions are read; the force on body 1
    is -(normalForce + shearForce) (Law2_ScGeom_ViscElPhys_Basic adds +f to body 2, -f to
    body 1; cs = 0 so there is no viscous shear part), and the branch vector runs from body 1
    to body 2's image, shifted by cellDist periods.
    """
    n = len(ids)
    pos = np.empty((n, 2))
    vel = np.empty((n, 2))
    omega = np.empty(n)
    radius = np.empty(n)
    mass = np.empty(n)
    for k, i in enumerate(ids):
        b = O.bodies[int(i)]
        s = b.state
        p, v = s.pos, s.vel
        pos[k] = p[0], p[1]
        vel[k] = v[0], v[1]
        omega[k] = s.angVel[2]
        radius[k] = b.shape.radius
        mass[k] = s.mass
    size = O.cell.size
    c_pos1, c_branch, c_force, c_overlap, c_dmin = [], [], [], [], []
    for inter in O.interactions:
        if not inter.isReal:
            continue
        b1, b2 = O.bodies[inter.id1], O.bodies[inter.id2]
        p1, p2 = b1.state.pos, b2.state.pos
        c_dmin.append(2.0 * min(b1.shape.radius, b2.shape.radius))
        cd = inter.cellDist
        f = inter.phys.normalForce + inter.phys.shearForce
        c_pos1.append((p1[0], p1[1]))
        c_branch.append((p2[0] + cd[0] * size[0] - p1[0], p2[1] + cd[1] * size[1] - p1[1]))
        c_force.append((-f[0], -f[1]))
        c_overlap.append(inter.geom.penetrationDepth)
    m = len(c_overlap)
    return Snapshot(
        t=O.time, length=float(size[0]), pos=pos, vel=vel, omega=omega, radius=radius,
        mass=mass, large=large,
        c_pos1=np.array(c_pos1).reshape(m, 2), c_branch=np.array(c_branch).reshape(m, 2),
        c_force=np.array(c_force).reshape(m, 2), c_overlap=np.array(c_overlap).reshape(m),
        c_dmin=np.array(c_dmin).reshape(m))


def save_scene(path):
    """O.save(path) for a .yade.gz path, written by Python: the same gzip-compressed binary
    archive (O.sceneToString), but a full disk raises OSError here, where O.save spins or
    crashes."""
    data = O.sceneToString()
    with gzip.open(path, "wb", compresslevel=6) as g:
        g.write(data)


def load_scene(path):
    """Load a saved YADE scene (replacing the current one); return the step it is at."""
    O.load(path)
    return O.iter


def start_from_scene(path):
    """Load a saved YADE scene (replacing the current one) and return its :func:`read_start`."""
    O.load(path)
    return read_start()


def read_bed():
    """(n_bed, 2) array of the bed disks (x centre wrapped into the cell, diameter), d_s,
    sorted along x."""
    return np.array(sorted((b.state.pos[0] % O.cell.size[0], 2 * b.shape.radius)
                           for b in O.bodies
                           if b is not None and b.groupMask == BED and b.isClumpMember))


def read_start():
    """The current scene's grains (with velocities) and bed as a lib.physics.scene.Start, for a run that
    continues from this state (``init``). Grains in id order, bed disks sorted along x."""
    ids, large = grain_ids()
    snap = read_state(ids, large)
    bed = read_bed()
    return Start(grains=Grains(d=2 * snap.radius, large=large, pos=snap.pos), vel=snap.vel,
                 omega=snap.omega, bed=Bed(x=bed[:, 0], d=bed[:, 1]), ly=float(O.cell.size[1]))
