"""Building YADE objects from lib's pure descriptions (imported only inside YADE).

The material makes YADE's frictional viscoelastic law give the calibrated contact constants:
``Ip2_ViscElMat_ViscElMat_ViscElPhys`` combines two materials' explicit kn, ks, cn, cs as springs
in series, x = x1 x2 / (x1 + x2), so each material carries twice the contact value. Friction is
tan(min(frictionAngle1, frictionAngle2)), and cs = 0 (no tangential damping, as in the paper).
"""
import math

import numpy as np
from yade import (O, Body, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, InteractionLoop,
                  Ig2_Sphere_Sphere_ScGeom, Ip2_ViscElMat_ViscElMat_ViscElPhys,
                  Law2_ScGeom_ViscElPhys_Basic, Matrix3, NewtonIntegrator, Sphere, State, ViscElMat,
                  Vector3, Aabb)

from lib.physics import scene
from yade_scripts import state


def material(cal, mu):
    """ViscElMat whose self-contact has kn, ks = ktkn kn, cn from ``cal`` and cs = 0."""
    return ViscElMat(kn=2 * cal.kn, ks=2 * cal.ks, cn=2 * cal.cn, cs=0.0,
                     frictionAngle=math.atan(mu), density=1.0, label="grains")


def disk(center, radius, mat, fixed=False):
    """A sphere that moves as a 2D disk in the xy plane.

    Mass and inertia are set to the disk values m = pi r^2 (rho = 1, areal) and I = m r^2 / 2;
    ``utils.sphere`` would give the 3D values 4/3 pi r^3 and 2/5 m r^2. The velocity starts at
    zero. A grain has no blocked DOF: a sphere at z = 0 whose contacts all lie in that plane gets
    no z force and no x, y torque, so z, v_z, omega_x, omega_y stay exactly 0 (tested) and every
    result has the bits it had with 'zXY' blocked (docs/benchmark.md). A fixed disk is
    non-dynamic, every DOF blocked.
    """
    b = Body()
    b.shape = Sphere(radius=radius, color=(0.8, 0.8, 0.8))
    b.material = mat
    b.state = State()
    b.state.pos = Vector3(center[0], center[1], 0.0)
    m = math.pi * radius ** 2
    b.state.mass = m
    b.state.inertia = Vector3(1.0, 1.0, m * radius ** 2 / 2)   # x, y: their torques are 0
    b.bound = Aabb(color=(0, 1, 0))
    b.dynamic = not fixed            # False blocks every DOF, True none
    return b


def engines(gravity, verlet_dist, sampler_engines=()):
    """The engine list of every scene: no damping (NewtonIntegrator's default is 0.2)."""
    return [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=verlet_dist, label="collider"),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
                        [Law2_ScGeom_ViscElPhys_Basic()], label="loop"),
        NewtonIntegrator(damping=0.0, gravity=Vector3(*gravity), label="newton"),
        *sampler_engines,
    ]


def chute_scene(p, cal, verlet_dist, sampler_engines, start=None):
    """Create the periodic chute of parameters ``p`` in O (replacing any scene) and return
    (lib.physics.scene.Cell, meta dict with N_bed and nu_deposit).

    One numpy Generator seeded by ``seed`` draws sizes, bed and deposit (lib.physics.scene). The bed's
    disks are clumped into one non-dynamic body, whose members never collide with each other;
    grains are tagged by groupMask (yade_scripts.state). Gravity g (sin theta, -cos theta). The
    cell never deforms: homoDeform = 0 drops the mean-field velocity terms that YADE's default
    (2) adds for every body every step, all zero here (same bits, docs/benchmark.md).
    With ``start`` (a lib.physics.scene.Start) its grains, velocities and bed replace the random draw:
    only the state is taken over, every contact and engine is new (kn, dt, theta of ``p``).
    """
    if start is None:
        rng = np.random.default_rng(p["seed"])          # the only source of randomness
        grains = scene.draw_grains(p, rng)
        bed = scene.make_bed(p["L"], p["poly"], rng)
        grains, nu_dep = scene.deposit(grains, p["L"], p["nuInit"], rng, layered=bool(p["layered"]),
                                       graded=bool(p["graded"]))
    else:
        grains, bed, nu_dep = start.grains, start.bed, float("nan")
    cell = scene.make_cell(p["L"], grains, p["verletDist"])
    if start is not None and start.ly > cell.ly:        # keep the source's head room
        cell = scene.Cell(cell.lx, start.ly, cell.lz, scene.y_top_limit(start.ly))

    O.reset()
    O.periodic = True
    O.cell.hSize = Matrix3(cell.lx, 0, 0, 0, cell.ly, 0, 0, 0, cell.lz)
    O.cell.homoDeform = 0
    mat = O.materials[O.materials.append(material(cal, p["mu"]))]
    bed_bodies = [disk((x, scene.BED_Y), d / 2, mat, fixed=True) for x, d in zip(bed.x, bed.d)]
    for b in bed_bodies:
        b.groupMask = state.BED
    clump_id, _ = O.bodies.appendClumped(bed_bodies)
    clump = O.bodies[clump_id]
    clump.dynamic = False
    clump.state.blockedDOFs = "xyzXYZ"
    clump.groupMask = state.BED
    bodies = []
    for k, ((x, y), d, is_large) in enumerate(zip(grains.pos, grains.d, grains.large)):
        b = disk((x, y), d / 2, mat)
        b.groupMask = state.LARGE if is_large else state.SMALL
        if start is not None:
            b.state.vel = Vector3(start.vel[k, 0], start.vel[k, 1], 0.0)
            b.state.angVel = Vector3(0.0, 0.0, start.omega[k])
        bodies.append(b)
    O.bodies.append(bodies)
    th = math.radians(p["theta"])
    O.engines = engines((math.sin(th), -math.cos(th), 0.0), verlet_dist, sampler_engines)
    O.dt = cal.dt
    return cell, dict(N_bed=len(bed.d), nu_deposit=nu_dep)
