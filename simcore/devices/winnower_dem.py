"""The winnower as a full DEM run on simcore.simulation.Simulation: Hertz-Mindlin with
grain-grain contacts and the materials of Tables 1-2 of the winnower source ("Design
and Optimization of Rice Grain Screening System Based on DEM-CFD Coupled Rice Seed
Testing Platform", MDPI, 2022).

It flies the very grains of the dilute flight (simcore.devices.winnower.run_winnower:
same feed, radii and drag factors from the same seed) through the same air field, but
lets them collide; it is what a study runs (``model = "dem"``, the default).

The engine has one density per material, so the density scatter of the unfilled grains
is carried by the drag factor instead: in flight the air's pull on a grain is
(C_d A drag_factor / m) |u - v| (u - v), and the Reynolds number does not depend on the
density, so scaling drag_factor by rho_material / rho_grain gives the same flight.
Only the collisions see the material's mass.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from simcore.devices.base import check_seed
from simcore.devices.winnower_common import (
    FILLED,
    OUTLET1,
    OUTLET2,
    SPECIES,
    WinnowerParams,
    WinnowerResult,
    feed,
    tally,
)
from simcore.errors import SimcoreInputError
from simcore.materials import preset
from simcore.sensors import Exit, Exits
from simcore.simulation import Simulation

MATERIAL = {FILLED: "filled_grain", 1: "unfilled_grain"}


def outlets(p: WinnowerParams) -> Exits:
    """The splitter's height (located crossing point: outlet 1 upstream of the edge, 2
    downstream) and the device's end (outlet 2)."""
    return Exits([Exit("floor", (0.0, 0.0, -1.0), p.splitter_depth, locate=True),
                  Exit("end", (1.0, 0.0, 0.0), p.device_length)])


def run_winnower_dem(params: WinnowerParams | Mapping | None = None, seed: int = 0,
                     chunk: float = 0.005, dt_fraction: float = 0.2) -> WinnowerResult:
    """DEM run of the winnower; ``chunk`` s between insertions and outlet checks,
    ``dt_fraction`` of the Rayleigh time of the smallest grain as the time step."""
    if params is None:
        params = WinnowerParams()
    elif not isinstance(params, WinnowerParams):
        params = WinnowerParams.from_plan(params)
    p = params
    seed = check_seed("winnower", seed)
    rng = np.random.default_rng(seed)
    species, t0, pos0, vel0, radius, mass, dfac = feed(p, rng)
    table = preset("seed003")
    r_min = float(radius.min())
    dt = dt_fraction * min(table[m].rayleigh_time(r_min) for m in MATERIAL.values())
    sim = Simulation(table, seed=seed, threads=1, sample_interval=chunk, dt=dt,
                     domain=((-0.2, -0.5, -p.splitter_depth - 0.1),
                             (p.device_length + 0.1, 0.5, p.vertical_distance + 0.2)))
    dens = mass / (4.0 / 3.0 * math.pi * radius ** 3)
    mat_dens = np.array([table[MATERIAL[int(s)]].density for s in species])
    drag = dfac * mat_dens / dens
    for k, name in MATERIAL.items():
        sim.add_species(SPECIES[k], name)
    if p.air_speed > 0 or p.air_csv:
        sim.set_air(p.air_field(seed))
    n = species.size
    index_of_id: dict[int, int] = {}
    sensor = outlets(p)
    sim.add_sensor(sensor)
    order = np.argsort(t0, kind="stable")
    # the simulation clock starts at the first release (feed time = sim time + offset),
    # so the engine never starts empty; releases are kept to within one chunk
    offset = float(t0[order[0]])
    nxt = 0
    while sim.time + offset < p.t_max:
        batch = []
        while nxt < n and t0[order[nxt]] < sim.time + offset + chunk:
            batch.append(order[nxt])
            nxt += 1
        if batch:
            _insert(sim, np.array(batch), pos0, vel0, radius, species, drag, index_of_id)
        if nxt >= n and sim.state.n_active == 0:
            break
        sim.run(chunk)
    t = sim.time + offset
    left = sensor.result()
    outcome = np.zeros(n, dtype=np.int64)
    t_land = np.zeros(n)
    final_pos = pos0.copy()
    for k, exit_, q, t_cross in zip(left.ids, left.exit, left.pos, left.t):
        g = index_of_id[int(k)]
        floor = left.names[exit_] == "floor"
        outcome[g] = OUTLET1 if (floor and q[0] < p.x_split) else OUTLET2
        t_land[g] = t_cross
        final_pos[g] = q
    t_land[outcome > 0] += offset
    if np.any(outcome == 0) and sim.state.n_active:
        raise SimcoreInputError(
            f"winnower DEM: {int(np.sum(outcome == 0))} grains still in flight at t = {t:.3g} s")
    return tally(p, seed, species, outcome, radius, drag, t0, t_land, final_pos)


def _insert(sim, batch, pos0, vel0, radius, species, drag, index_of_id):
    """Add grains at their port positions, lifted by a diameter while they would overlap
    a grain already there (the port is a queue, not a mixer)."""
    st = sim.state
    act = np.flatnonzero(st.active[:st.n])
    others_p = st.pos[act]
    others_r = st.radius[act]
    placed_p: list[np.ndarray] = []
    placed_r: list[float] = []
    for k in batch:
        p = pos0[k].copy()
        for _ in range(100):
            cand_p = np.vstack([others_p] + ([np.array(placed_p)] if placed_p else []))
            cand_r = np.concatenate([others_r, np.array(placed_r)])
            if cand_p.size == 0 or np.all(np.linalg.norm(cand_p - p, axis=1)
                                          > cand_r + radius[k] + 1e-6):
                break
            p[2] += 2.0 * radius[k]
        placed_p.append(p)
        placed_r.append(radius[k])
    ids = sim.add_particles(np.array(placed_p), radius[batch],
                            [SPECIES[int(s)] for s in species[batch]],
                            vel=vel0[batch], drag_factor=drag[batch])
    for i, k in zip(ids, batch):
        index_of_id[int(i)] = int(k)
