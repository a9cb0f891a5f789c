"""The winnower's one-way coupling checked by a two-way run (simcore/devices/README.md,
"One-way coupling"): the grains' mean pull on the air, put back into the computed
chamber air as a momentum source, and the change of the field along the grains' path.

    python benchmarks/winnower_two_way.py [--width-mm 50] [--air-speed 7] [--spread-mm 20]

The dilute flight of the source's feed (random seed 1) is flown through the one-way
field in steps of ``dt``; the air's force on each grain, m (dv/dt + g), is summed per
cell into an impulse; its time mean over the feed, with the opposite sign, becomes a
momentum source per unit mass of air, spread across y over ``--spread-mm`` (the port's
20 mm: an upper bound; the plane field's 150 mm depth: the model's own coupling). The
fields with and without the source then march the same pseudo-time from the one-way
field (so the solver's own drift cancels), and the removal rate is flown through both.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from simcore.devices import winnower_chamber as wc
from simcore.devices.winnower import _fly, run_winnower
from simcore.devices.winnower_common import GRAVITY, WinnowerParams, feed
from simcore.fluid import steady_field


def grain_impulse(p: WinnowerParams, solver, seed: int = 1) -> np.ndarray:
    """Impulse (N s) of the air on the grains per cell of the plane field, (nx, ny, 2):
    device x and z components."""
    rng = np.random.default_rng(seed)
    species, t0, pos, vel, radius, mass, dfac = feed(p, rng)
    code, prm, meta, uvw = p.air_field(seed).kernel_args()
    d = solver.domain
    h = float(d.h[0])
    nx, ny = d.shape[0], d.shape[1]
    imp = np.zeros((nx, ny, 2))
    tcur, alive = t0.copy(), np.ones(t0.size, bool)
    t = float(t0.min())
    while alive.any() and t < p.t_max:
        t += p.dt
        idx = np.flatnonzero(alive & (tcur < t))
        if idx.size == 0:
            continue
        ps, vs = pos[idx].copy(), vel[idx].copy()
        oc, tl = np.zeros(idx.size, np.int64), np.zeros(idx.size)
        _fly(ps, vs, tcur[idx], radius[idx], mass[idx], dfac[idx], code, prm, meta, uvw, p.dt, t,
             p.x_split, -p.splitter_depth, p.device_length, oc, tl)
        step = tl - tcur[idx]
        ok = step > 0
        force = mass[idx, None] * ((vs - vel[idx]) / np.where(ok, step, 1.0)[:, None]
                                   + np.array([0.0, 0.0, GRAVITY]))
        mid = 0.5 * (ps + pos[idx])
        i = np.clip(((mid[:, 0] - d.lo[0]) / h).astype(int), 0, nx - 1)
        j = np.clip(((mid[:, 2] - d.lo[1]) / h).astype(int), 0, ny - 1)
        for c, comp in ((0, 0), (1, 2)):
            np.add.at(imp[:, :, c], (i[ok], j[ok]), force[ok, comp] * step[ok])
        pos[idx], vel[idx], tcur[idx] = ps, vs, tl
        alive[idx[oc > 0]] = False
    return imp


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--width-mm", type=float, default=50.0)
    ap.add_argument("--air-speed", type=float, default=7.0)
    ap.add_argument("--spread-mm", type=float, default=20.0, help="y extent of the grains' pull on the air")
    ap.add_argument("--pseudo-time", type=float, default=1.0, help="s marched by both fields")
    a = ap.parse_args(argv)
    p = WinnowerParams.from_plan({"section_width_mm": a.width_mm, "air_speed": a.air_speed, "air": "cfd",
                                  "splitter_offset_mm": wc.CALIBRATED_SPLITTER_OFFSET * 1e3,
                                  "unfilled_density_sd": wc.CALIBRATED_UNFILLED_DENSITY_SD})
    ch = p.chamber()
    cpu = time.process_time()

    def field():
        return steady_field(ch.domain(), turbulence="k_epsilon", cache_dir=wc.default_cache_dir(), **wc.STEADY)[0]

    base = field()
    d = base.domain
    imp = grain_impulse(p, base)
    force = imp / p.feed_duration                     # mean force of the air on the grains, N per cell
    print(f"mean force of the air on the grains: x {force[..., 0].sum() * 1e3:.3g} mN, "
          f"z {force[..., 1].sum() * 1e3:.3g} mN")
    src = -force / (d.rho * d.h[0] * d.h[1] * a.spread_mm * 1e-3)   # per unit mass of air, m/s^2
    one, two = field(), field()
    for axis in range(2):
        cell = np.zeros(two.dims)
        cell[d.inner[0], d.inner[1], 0] = src[..., axis]
        two.src[axis][...] = 0.5 * (cell + np.roll(cell, -1, axis=axis))   # onto the faces
    dt = min(one.stable_dt(0.5), two.stable_dt(0.5))
    one.advance(a.pseudo_time, dt)
    two.advance(a.pseudo_time, dt)
    c0 = base.cell_velocity()[:, :, 0, :2]
    c1, c2 = one.cell_velocity()[:, :, 0, :2], two.cell_velocity()[:, :, 0, :2]
    diff = np.linalg.norm(c2 - c1, axis=-1)
    path = np.linalg.norm(imp, axis=-1) > 0
    speed = np.linalg.norm(c1, axis=-1)
    fast = path & (speed > 0.5)
    u0 = a.air_speed
    print(f"{int(path.sum())} cells on the grains' path; change of the air there: max {diff[path].max() / u0:.2%} "
          f"of U0, mean {diff[path].mean() / u0:.2%}; max {np.max(diff[fast] / speed[fast]):.2%} of the local "
          f"speed (> 0.5 m/s); the one-way field's own drift over the same time: max "
          f"{np.linalg.norm(c1 - c0, axis=-1)[path].max() / u0:.2%} of U0")
    moved = 0
    for seed in (1, 2, 3):
        ref = p.air_field(seed)
        r1 = run_winnower(p, seed, air=wc.to_device_frame(one, ch.depth, ref.drag, ref.turbulence))
        r2 = run_winnower(p, seed, air=wc.to_device_frame(two, ch.depth, ref.drag, ref.turbulence))
        moved += int(np.sum(r1.outcome != r2.outcome))
        print(f"seed {seed}: R_L one-way {r1.removal_rate:.1f} %, two-way {r2.removal_rate:.1f} %; filled grains "
              f"in outlet 2 {r1.filled_outlet2} / {r2.filled_outlet2}")
    print(f"grains in another outlet: {moved} of {3 * r1.outcome.size}; {time.process_time() - cpu:.1f} s CPU")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
