"""Verification group "clumps": rigid clumps (simcore.clump_sim).

``cases()`` returns simcore.verify.base.Case rows (expected from theory or from the
engine's plain sphere, measured, relative error, tolerance):

- one-sphere clump vs the engine's sphere: the same bounce on an inclined wall (with
  friction and spin), same positions to 1e-9 relative (exact but for the order of a few
  additions);
- a free two-sphere dumbbell: angular momentum and kinetic energy after 10^4 steps
  (theory: both conserved; tolerance 0.1 %, issue 9);
- a 6-sphere rice grain dropped tilted by 50 degrees on a plane: its long axis ends
  horizontal (theory: an even chain of inscribed spheres rests on its two equal central
  spheres, |axis_z| = 0); measured sin of the tilt, tolerance 0.01 (0.6 degrees);
- the rice grain's inertia vs the prolate spheroid's (I = m (a^2 + b^2)/5) at n = 41.
"""

from __future__ import annotations

import math

import numpy as np

from simcore.clump_sim import ClumpSimulation
from simcore.clumps import make_template, rice_grain, single_sphere
from simcore.rigid import quat_from_axis_angle
from simcore.simulation import Simulation
from simcore.verify.base import Case
from simcore.verify.base import relative_case as _case
from simcore.walls import Plane


def single_sphere_vs_sphere(duration: float = 0.03):
    """(sphere sim, clump sim) after the same bounce: r 2 mm filled grain on a 17-degree
    steel plane, launched sideways with spin (seed 003 materials)."""
    r = 2e-3
    sphere, clump = Simulation("seed003", seed=1), ClumpSimulation("seed003", seed=1)
    for s in (sphere, clump):
        s.add_wall(Plane((0, 0, 0), (0, 0.3, 1), material="steel"))
    sphere.add_particles([[0, 0, 0.004]], r, "filled_grain", vel=[[0.3, 0, -0.2]], omega=[[0, 5, 0]])
    clump.add_clumps(single_sphere(r), [[0, 0, 0.004]], species="filled_grain", vel=[[0.3, 0, -0.2]],
                     omega=[[0, 5, 0]])
    for s in (sphere, clump):
        s.run(duration)
    return [sphere, clump]


def dumbbell_free_rotation(steps: int = 10_000):
    """A dumbbell of two overlapping 1 mm spheres 3 mm apart spinning freely (no gravity):
    (L0, L, E0, E, |q| - 1)."""
    tpl = make_template("dumbbell", [[-1.5e-3, 0, 0], [1.5e-3, 0, 0]], [1e-3, 1e-3])
    s = ClumpSimulation("seed003", gravity=(0, 0, 0), seed=0, sample_interval=0.05)
    s.add_clumps(tpl, [[0, 0, 0]], quat=quat_from_axis_angle([0, 1, 1], 0.4), species="filled_grain",
                 omega=[[30.0, 200.0, -50.0]])
    l0 = s.bodies_state.angmom[0].copy()
    e0 = s.kinetic_energy()
    s.step(steps)
    drift = float(np.linalg.norm(s.bodies_state.quat[0]) - 1)
    return l0, s.bodies_state.angmom[0].copy(), e0, s.kinetic_energy(), drift


def grain_settles(duration: float = 0.3, n: int = 6, tilt_deg: float = 50.0):
    """A rice grain (7.2 x 2 mm, n spheres) dropped tilted onto a steel plane (seed 002
    grain: soft, so large steps); returns the ClumpSimulation after ``duration`` s."""
    g = rice_grain(7.2e-3, 2e-3, n=n)
    s = ClumpSimulation("seed002", seed=0)
    s.add_wall(Plane((0, 0, 0), (0, 0, 1), material="steel"))
    s.add_clumps(g, [[0, 0, 0.005]], quat=quat_from_axis_angle([0, 1, 0], math.radians(tilt_deg)),
                 species="grain", omega=[[0.0, 0.0, 3.0]])
    s.run(duration)
    return s


def clump_cases() -> list[Case]:
    out = []
    a, b = single_sphere_vs_sphere()
    # measured = |x| + |x_clump - x_sphere|, so the relative error is the distance between them
    for what, x, y in (("position (m)", a.state.pos[0], b.bodies_state.com[0]),
                       ("velocity (m/s)", a.state.vel[0], b.bodies_state.vel[0]),
                       ("spin (rad/s)", a.state.omega[0], b.bodies()["omega"][0])):
        ref = float(np.linalg.norm(x))
        out.append(_case(f"clump: one-sphere clump vs sphere after a bounce, {what}", ref,
                         ref + float(np.linalg.norm(y - x)), 1e-9))
    l0, l1, e0, e1, _ = dumbbell_free_rotation()
    out.append(_case("clump: dumbbell |L| after 1e4 steps (kg m^2/s)", float(np.linalg.norm(l0)),
                     float(np.linalg.norm(l1)), 1e-3))
    out.append(_case("clump: dumbbell energy after 1e4 steps (J)", e0, e1, 1e-3))
    s = grain_settles()
    tilt = abs(float(s.bodies()["axis"][0, 2]))
    out.append(Case("clump: settled grain sin(tilt of long axis)", 0.0, tilt, tilt, 0.01, tilt <= 0.01))
    g = rice_grain(7.2e-3, 2e-3, n=41)
    av, bv = 3.6e-3, 1.0e-3
    vol = 4 / 3 * math.pi * av * bv * bv
    out.append(_case("clump: 41-sphere grain I_perp vs spheroid (m^5)", 0.2 * vol * (av * av + bv * bv),
                     float(g.inertia_per_density[2]), 0.02))
    return out


def cases(quick: bool = False) -> list[Case]:
    """The clump cases (all are quick)."""
    return clump_cases()


__all__ = ["cases", "clump_cases", "dumbbell_free_rotation", "grain_settles", "single_sphere_vs_sphere"]
