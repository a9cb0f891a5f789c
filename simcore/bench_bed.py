"""The benchmark bed of ``simcore.bench``: spheres on a face-centred cubic lattice in contact in a
box of five planes, for the contact-model variants compared with LAMMPS. Its own module so that
other benchmarks (simcore.fluid.bench's coupled 20 k bed) build the same bed without importing
the benchmark driver (which calls them)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from simcore.materials import SOYBEAN_RADIUS, MaterialTable, preset
from simcore.simulation import Simulation
from simcore.walls import Plane

SIZES = {"2k": (8, 8, 8), "20k": (17, 17, 17), "100k": (29, 29, 30)}


def fcc_bed(cells, r):
    """Sphere centres (m) of an FCC lattice of nx x ny x nz cells in contact, and the box (m)."""
    a = 2.0 * math.sqrt(2.0) * r
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    nx, ny, nz = cells
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), -1).reshape(-1, 1, 3)
    pos = ((g + basis[None]) * a).reshape(-1, 3) + r
    box = np.array([(nx - 0.5) * a + 2 * r, (ny - 0.5) * a + 2 * r, 2 * (nz + 2) * a])
    return pos, box


VARIANTS = {  # name: (contact model, rolling friction on both sides)
    "hertz_mindlin": ("hertz_mindlin", False),
    "linear": ("linear", False),
    "hertz_mindlin_rolling": ("hertz_mindlin", True),
}


def without_rolling(tab: MaterialTable) -> MaterialTable:
    """The same table with every rolling friction set to 0 (the like-for-like line)."""
    return MaterialTable(tab.materials, {k: replace(p, rolling_friction=0.0) for k, p in tab.pairs.items()},
                         tab.name + "_no_rolling")


def model_setup(variant):
    model, rolling = VARIANTS[variant]
    if model == "hertz_mindlin":
        tab, species, r = preset("seed003"), "filled_grain", 1.5e-3
    else:
        tab, species, r = preset("seed000"), "soybean", SOYBEAN_RADIUS
    return (tab if rolling else without_rolling(tab)), species, r, model


def make_sim(variant, cells, threads):
    tab, species, r, model = model_setup(variant)
    pos, box = fcc_bed(cells, r)
    sim = Simulation(tab, model=model, threads=threads, sample_interval=1.0)
    for point, normal in (((0, 0, 0), (0, 0, 1)), ((0, 0, 0), (1, 0, 0)), ((box[0], 0, 0), (-1, 0, 0)),
                          ((0, 0, 0), (0, 1, 0)), ((0, box[1], 0), (0, -1, 0))):
        sim.add_wall(Plane(point, normal, material="steel"))
    sim.add_particles(pos, r, species)
    sim.step(20)  # first neighbour build and forces, outside the timing
    return sim
