"""Winnower of the source "Design and Optimization of Rice Grain Screening System Based
on DEM-CFD Coupled Rice Seed Testing Platform" (MDPI, 2022), Tables 4-5: filled and
unfilled rice grains fall from a drop port through a horizontal air jet; heavy grains
fall into outlet 1, light ones are blown over the splitter into outlet 2.

Geometry (SI, m; x along the jet, z up, y across; sketch in simcore/devices/README.md):
the jet outlet (``outlet_depth`` 150 mm across y, ``section_width`` high in z) is
centred at the origin and blows along +x; the drop port's centre is at
(``horizontal_distance``, 0, ``vertical_distance``); the splitter's top edge runs
across y at x = horizontal_distance + ``splitter_offset``, z = -``splitter_depth``.
A grain that reaches z = -splitter_depth upstream of the edge is in outlet 1,
downstream in outlet 2 (so is a grain blown past x = ``device_length``).

Two models of the flight, chosen by ``model``:

- ``"dem"`` (the default, what a study runs): the engine's Hertz-Mindlin DEM with
  grain-grain contacts (simcore.devices.winnower_dem), gravity and the air drag of
  simcore.air (the source's eq. 9);
- ``"dilute"``: the same grains (same seed) flown independently, gravity and drag only,
  by the midpoint kernel below: no contacts, about 60x cheaper, and within a grain or two
  of the DEM at the source's feed (the comparison is in the README).

The sources of spread, the two calibrated constants and the comparison with Table 4 are
in simcore/devices/README.md.

Entry point for a DOE plan: :func:`simulate` (plan names in mm and m/s, :data:`PARAMETERS`);
the richer API is :class:`WinnowerParams`, :func:`run_winnower` (dilute),
:func:`simcore.devices.winnower_dem.run_winnower_dem` and :class:`WinnowerResult`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping

import numpy as np
from numba import njit

from simcore.air import AIR_NONE, GriddedAir, RectangularJet, air_drag
from simcore.devices.base import Device, check_seed, figure
from simcore.devices.winnower_common import (
    CALIBRATED_SPLITTER_OFFSET,
    CALIBRATED_UNFILLED_DENSITY_SD,
    FILLED,
    GRAVITY,
    SPECIES,
    UNFILLED,
    WinnowerParams,
    WinnowerResult,
    feed,
    params_from_mapping,
    tally,
)
from simcore.devices.winnower_dem import run_winnower_dem
from simcore.errors import SimcoreInputError


# --------------------------------------------------------------------------- kernel
@njit(cache=True)
def _fly(pos, vel, t0, radius, mass, drag_factor, code, params, meta, uvw,
         dt, t_max, x_split, z_floor, x_end, outcome, t_land):
    """Midpoint (RK2) flight of independent grains under gravity and drag.

    Each grain i starts at pos[i] at time t0[i]; it is stopped when it crosses the
    collection plane z = z_floor (outcome 1 upstream of x_split, 2 downstream), or
    passes x_end (outcome 2). pos/vel are overwritten with the final state.
    """
    n = pos.shape[0]
    for i in range(n):
        x, y, z = pos[i, 0], pos[i, 1], pos[i, 2]
        vx, vy, vz = vel[i, 0], vel[i, 1], vel[i, 2]
        m = mass[i]
        r = radius[i]
        df = drag_factor[i]
        t = t0[i]
        outcome[i] = 0
        while t < t_max:
            fx, fy, fz = air_drag(code, params, meta, uvw, x, y, z, vx, vy, vz, r, df, t)
            ax, ay, az = fx / m, fy / m, fz / m - GRAVITY
            hx = x + 0.5 * dt * vx
            hy = y + 0.5 * dt * vy
            hz = z + 0.5 * dt * vz
            hvx = vx + 0.5 * dt * ax
            hvy = vy + 0.5 * dt * ay
            hvz = vz + 0.5 * dt * az
            fx, fy, fz = air_drag(code, params, meta, uvw, hx, hy, hz, hvx, hvy, hvz, r, df,
                                  t + 0.5 * dt)
            nz = z + dt * hvz
            nx = x + dt * hvx
            if nz <= z_floor:
                # crossing point by linear interpolation within the step
                s = (z - z_floor) / (z - nz) if z > nz else 1.0
                x = x + s * (nx - x)
                y = y + s * dt * hvy
                z = z_floor
                t = t + s * dt
                outcome[i] = 1 if x < x_split else 2
                vx, vy, vz = hvx, hvy, hvz
                break
            x = nx
            y = y + dt * hvy
            z = nz
            vx = vx + dt * fx / m
            vy = vy + dt * fy / m
            vz = vz + dt * (fz / m - GRAVITY)
            t += dt
            if x >= x_end:
                outcome[i] = 2
                break
        pos[i, 0], pos[i, 1], pos[i, 2] = x, y, z
        vel[i, 0], vel[i, 1], vel[i, 2] = vx, vy, vz
        t_land[i] = t


def run_winnower(params: WinnowerParams | Mapping | None = None, seed: int = 0,
                 air=None, vtk_dir=None, vtk_every: float = 0.05) -> WinnowerResult:
    """Run the winnower. ``params``: WinnowerParams or a plan mapping; ``seed`` fixes the
    feed, the grain scatter and the turbulence. ``air`` overrides the air field.
    ``vtk_dir``: write ParaView snapshots of the grains every ``vtk_every`` s there
    (``winnower_particles_*.vtp`` and ``winnower_particles.pvd``), and with air = "cfd"
    the computed air beside them (``winnower_air.vtr``, same frame)."""
    p = DEVICE.coerce(params)
    seed = check_seed("winnower", seed)
    rng = np.random.default_rng(seed)
    species, t0, pos, vel, radius, mass, dfac = feed(p, rng)
    field = air if air is not None else p.air_field(seed)
    if p.air_speed == 0.0 and air is None and not p.air_csv:
        code, prm, meta, uvw = AIR_NONE, np.zeros(10), np.zeros(9), np.zeros(1)
    else:
        code, prm, meta, uvw = field.kernel_args()
    outcome = np.zeros(len(species), dtype=np.int64)
    t_land = np.zeros(len(species))
    fall = math.sqrt(2.0 * (p.vertical_distance + p.splitter_depth) / GRAVITY)
    x_split = p.x_split
    if vtk_dir is not None:
        _snapshots(vtk_dir, vtk_every, p.feed_duration + fall + 0.5, species, t0, pos, vel,
                   radius, mass, dfac, (code, prm, meta, uvw), p, x_split)
    _fly(pos, vel, t0, radius, mass, dfac, code, prm, meta, uvw, p.dt, p.t_max,
         x_split, -p.splitter_depth, p.device_length, outcome, t_land)

    return tally(p, seed, species, outcome, radius, dfac, t0, t_land, pos)


def _snapshots(folder, every, t_end, species, t0, pos, vel, radius, mass, dfac, air, p,
               x_split):
    """Grains released by each snapshot time, flown up to it (each grain is independent,
    so a snapshot is the same kernel stopped earlier)."""
    from simcore.io.vtk import write_particles, write_pvd
    try:
        every = float(every)
    except (TypeError, ValueError):
        every = -1.0
    if not every > 0:
        raise SimcoreInputError(f"winnower vtk_every must be > 0 s, got {every!r}")
    os.makedirs(folder, exist_ok=True)
    if p.air == "cfd" and p.air_speed > 0 and not p.air_csv:
        from simcore.devices.winnower_chamber import plane_field
        from simcore.fluid.io import write_vtr
        # the computed air beside the grains, in their frame (solver y, z = device z, y)
        write_vtr(plane_field(p.chamber())[0], os.path.join(folder, "winnower_air.vtr"), axes=(0, 2, 1))
    code, prm, meta, uvw = air
    entries = []
    for k, ts in enumerate(np.arange(every, t_end + 1e-12, every)):
        sel = np.flatnonzero(t0 <= ts)
        ps, vs = pos[sel].copy(), vel[sel].copy()
        oc = np.zeros(sel.size, dtype=np.int64)
        tl = np.zeros(sel.size)
        _fly(ps, vs, t0[sel], radius[sel], mass[sel], dfac[sel], code, prm, meta, uvw, p.dt, float(ts),
             x_split, -p.splitter_depth, p.device_length, oc, tl)
        name = f"winnower_particles_{k:05d}.vtp"
        write_particles(os.path.join(folder, name), ps, radius[sel], vs, species[sel],
                        sel, {"outlet": oc}, float(ts), "binary")
        entries.append((float(ts), name))
    write_pvd(os.path.join(folder, "winnower_particles.pvd"), entries)


def _run(p: WinnowerParams, seed: int) -> WinnowerResult:
    """The run a study makes: the DEM by default, the dilute flight on request."""
    return run_winnower_dem(p, seed) if p.model == "dem" else run_winnower(p, seed)


def trajectories(result: WinnowerResult, per_species: int = 30, n_times: int = 40):
    """Paths of a few grains of each species: (grain indices, times s, positions
    (k, n_times, 3) m). The run is re-flown from its seed (the feed is deterministic),
    each path stopped at the grain's landing."""
    p = result.params
    rng = np.random.default_rng(result.seed)
    species, t0, pos, vel, radius, mass, dfac = feed(p, rng)
    pick = np.concatenate([np.flatnonzero(species == sp)[:per_species] for sp in (0, 1)])
    code, prm, meta, uvw = (p.air_field(result.seed).kernel_args()
                            if p.air_speed > 0 or p.air_csv else
                            (AIR_NONE, np.zeros(10), np.zeros(9), np.zeros(1)))
    out = np.empty((pick.size, n_times, 3))
    for j, k in enumerate(pick):
        times = np.linspace(t0[k], result.t_land[k], n_times)
        for m, ts in enumerate(times):
            ps, vs = pos[k:k + 1].copy(), vel[k:k + 1].copy()
            oc, tl = np.zeros(1, dtype=np.int64), np.zeros(1)
            _fly(ps, vs, t0[k:k + 1], radius[k:k + 1], mass[k:k + 1], dfac[k:k + 1], code, prm,
                 meta, uvw, p.dt, float(ts), p.horizontal_distance + p.splitter_offset,
                 -p.splitter_depth, p.device_length, oc, tl)
            out[j, m] = ps[0]
    return pick, out


def _draw(res: WinnowerResult):
    """Side view (x-z): paths of some grains and where all grains landed, coloured by
    species, over the mean air (speed and streamlines in the jet's centre plane y = 0:
    the computed field's cells for air = "cfd", the jet or CSV field sampled otherwise).
    ``render_png(params, path, seed)`` draws the dilute flight of those params (the
    paths are re-flown without contacts in any case)."""
    from simcore.fluid.io import draw_field, draw_speed_streamlines

    p = res.params
    x_far = min(p.device_length, float(np.max(res.final_pos[:, 0])) + 0.05)
    xs = np.linspace(-0.02, max(x_far, p.horizontal_distance + p.splitter_offset + 0.05), 160)
    zs = np.linspace(-p.splitter_depth - 0.02, p.vertical_distance + 0.03, 80)
    fig, ax = figure(figsize=(8, 4), dpi=110)
    label = "mean air speed / m s$^{-1}$"
    if p.air == "cfd" and p.air_speed > 0 and not p.air_csv:
        from simcore.devices.winnower_chamber import plane_field
        # the solver's x-y plane is the device's x-z plane; its middle layer across is y = 0
        draw_field(ax, plane_field(p.chamber())[0], "xy", scale=1e3, cmap="Blues", line_colour="#4060a0",
                   label=label)
        xs = xs[xs <= p.chamber_length]
    else:
        mean_air = (GriddedAir.from_csv(p.air_csv) if p.air_csv else
                    RectangularJet(exit_speed=p.air_speed, slot_h=p.section_width, slot_w=p.outlet_depth))
        grid = np.array([[x, 0.0, z] for z in zs for x in xs])
        v = mean_air.velocity_at(grid)
        draw_speed_streamlines(ax, xs * 1e3, zs * 1e3, v[:, 0].reshape(len(zs), len(xs)),
                               v[:, 2].reshape(len(zs), len(xs)), cmap="Blues", line_colour="#4060a0",
                               streamlines=p.air_speed > 0 or bool(p.air_csv), label=label)
    pick, paths = trajectories(res)
    colours = {FILLED: "#c08020", UNFILLED: "#d02020"}
    for k, path_k in zip(pick, paths):
        ax.plot(path_k[:, 0] * 1e3, path_k[:, 2] * 1e3, "-", lw=0.6,
                color=colours[int(res.species[k])], alpha=0.6)
    for sp, colour in colours.items():
        sel = res.species == sp
        ax.scatter(res.final_pos[sel, 0] * 1e3, res.final_pos[sel, 2] * 1e3, s=6,
                   c=colour, label=f"{SPECIES[sp]} grain ({int(sel.sum())})")
    xs_edge = (p.horizontal_distance + p.splitter_offset) * 1e3
    ax.plot([xs_edge, xs_edge], [-p.splitter_depth * 1e3, zs[0] * 1e3], "k-", lw=2)
    ax.plot([p.horizontal_distance * 1e3], [p.vertical_distance * 1e3], "kv", ms=8,
            label="drop port")
    ax.set_xlim(xs[0] * 1e3, xs[-1] * 1e3)
    ax.set_ylim(zs[0] * 1e3, zs[-1] * 1e3)
    ax.set_xlabel("x / mm (along the jet)")
    ax.set_ylabel("z / mm")
    ax.set_title(f"winnower: removal rate {res.removal_rate:.1f} %, seed {res.seed}")
    ax.legend(loc="upper right", fontsize=7)
    return fig


DEVICE = Device(WinnowerParams, _run, draw=_draw, result_type=WinnowerResult, render_run=run_winnower)
PARAMETERS = DEVICE.parameters
simulate = DEVICE.simulate
render_png = DEVICE.render_png

__all__ = ["WinnowerParams", "WinnowerResult", "run_winnower", "run_winnower_dem", "simulate", "render_png",
           "trajectories", "params_from_mapping", "PARAMETERS", "DEVICE", "CALIBRATED_SPLITTER_OFFSET",
           "CALIBRATED_UNFILLED_DENSITY_SD", "FILLED", "UNFILLED", "SPECIES"]
