"""Particle factories: insert spheres of given species at given rates inside a box.

As EDEM's dynamic factory of seed 003_ca625a8f385a6e5b.txt (135 filled and 15 unfilled
grains per second, radius scaled by a factor drawn from N(1, 0.05)): each ``Feed`` is one
species with a rate (particles/s), a nominal radius and the standard deviation of the
radius scale; the factory places the spheres wholly inside its box, without overlap with
the particles already there or with each other, at random positions drawn from the
run's seeded ``numpy.random.Generator``.

The engine calls ``due(t_from, t_to, rng, pos, radius, active)`` at each event
(docs/simcore_interfaces.md). A particle that finds no free place after ``max_attempts``
tries waits in the backlog and is tried again at the next call, so the long-run rate is
the requested one as long as the box drains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from simcore._numba import kernel
from simcore.errors import SimcoreInputError
from simcore.motion import _finite, _vec3
from simcore.wall_kernels import wall_contact
from simcore.walls import WallSet

_ARRIVALS = ("steady", "poisson")
MAX_BATCH = 20000  # particles tried per call; more wait in the backlog (bounds the memory)


@kernel
def _place(cand, radii, others_pos, others_r, lo, cell, dims, wkinds, wparams, wtris, wstart, t):
    """First free candidate per particle (index into cand[p], or -1), in order, with a cell grid.

    A candidate is free when it touches no other sphere and no wall (packed WallSet arrays,
    at time t).

    cand (k, A, 3): candidate centres; a particle placed earlier blocks later ones. Cells are
    at least one reach (largest new radius + largest other radius) wide, so the 27 cells
    around a candidate hold every sphere it can touch; spheres outside the grid are clamped
    into its border cells, which keeps that true.
    """
    k = cand.shape[0]
    n0 = others_pos.shape[0]
    cap = n0 + k
    pos = np.empty((cap, 3))
    rad = np.empty(cap)
    head = np.full(dims[0] * dims[1] * dims[2], -1, dtype=np.int64)
    nxt = np.full(cap, -1, dtype=np.int64)
    m = 0
    for i in range(n0):
        pos[i] = others_pos[i]
        rad[i] = others_r[i]
        c = _cell_of(pos[i, 0], pos[i, 1], pos[i, 2], lo, cell, dims)
        nxt[i] = head[c]
        head[c] = i
        m += 1
    chosen = np.full(k, -1, dtype=np.int64)
    for p in range(k):
        r = radii[p]
        for a in range(cand.shape[1]):
            x = cand[p, a, 0]
            y = cand[p, a, 1]
            z = cand[p, a, 2]
            ix = min(max(int((x - lo[0]) / cell), 0), dims[0] - 1)
            iy = min(max(int((y - lo[1]) / cell), 0), dims[1] - 1)
            iz = min(max(int((z - lo[2]) / cell), 0), dims[2] - 1)
            free = True
            for w in range(wkinds.shape[0]):
                if wall_contact(wkinds[w], wparams[w], wtris, wstart[w], wstart[w + 1], t, x, y, z, r)[0] > 0.0:
                    free = False
                    break
            if not free:
                continue
            for jx in range(max(ix - 1, 0), min(ix + 2, dims[0])):
                for jy in range(max(iy - 1, 0), min(iy + 2, dims[1])):
                    for jz in range(max(iz - 1, 0), min(iz + 2, dims[2])):
                        j = head[(jx * dims[1] + jy) * dims[2] + jz]
                        while j >= 0:
                            dx = x - pos[j, 0]
                            dy = y - pos[j, 1]
                            dz = z - pos[j, 2]
                            s = r + rad[j]
                            if dx * dx + dy * dy + dz * dz < s * s:
                                free = False
                                break
                            j = nxt[j]
                        if not free:
                            break
                    if not free:
                        break
                if not free:
                    break
            if free:
                chosen[p] = a
                pos[m, 0] = x
                pos[m, 1] = y
                pos[m, 2] = z
                rad[m] = r
                c = (ix * dims[1] + iy) * dims[2] + iz
                nxt[m] = head[c]
                head[c] = m
                m += 1
                break
    return chosen


@kernel
def _cell_of(x, y, z, lo, cell, dims):
    ix = min(max(int((x - lo[0]) / cell), 0), dims[0] - 1)
    iy = min(max(int((y - lo[1]) / cell), 0), dims[1] - 1)
    iz = min(max(int((z - lo[2]) / cell), 0), dims[2] - 1)
    return (ix * dims[1] + iy) * dims[2] + iz


@dataclass(frozen=True)
class Feed:
    """One species fed by a factory.

    species: the species name (or id) registered in the Simulation; rate: particles/s (> 0);
    radius: nominal radius, m (> 0); radius_sd: standard deviation of the radius scale
    factor (dimensionless, 0 = monodisperse; seed 003: 0.05); radius_clip: the scale is
    drawn from N(1, radius_sd) truncated to 1 +- radius_clip * radius_sd (resampled, not
    piled on the bounds); velocity: mean initial velocity, m/s; velocity_sd: standard
    deviation of each velocity component, m/s.
    """

    species: str | int
    rate: float
    radius: float
    radius_sd: float = 0.0
    radius_clip: float = 3.0
    velocity: tuple = (0.0, 0.0, 0.0)
    velocity_sd: float = 0.0

    def __post_init__(self):
        if isinstance(self.species, bool) or not isinstance(self.species, (str, int, np.integer)) or (
                isinstance(self.species, str) and not self.species):
            raise SimcoreInputError(f"feed species {self.species!r} must be a species name or id")
        what = f"feed {self.species!r}"
        rate = _finite(self.rate, f"{what} rate (particles/s)")
        if rate <= 0.0:
            raise SimcoreInputError(f"{what}: rate {rate!r} particles/s must be > 0")
        radius = _finite(self.radius, f"{what} radius (m)")
        if radius <= 0.0:
            raise SimcoreInputError(f"{what}: radius {radius!r} m must be > 0")
        sd = _finite(self.radius_sd, f"{what} radius_sd", 0.0)
        clip = _finite(self.radius_clip, f"{what} radius_clip", 0.0)
        if 1.0 - clip * sd <= 0.0:
            raise SimcoreInputError(
                f"{what}: radius scale 1 - radius_clip*radius_sd = {1.0 - clip * sd:.3g} would allow "
                "radii <= 0: lower radius_clip or radius_sd")
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "radius_sd", sd)
        object.__setattr__(self, "radius_clip", clip)
        object.__setattr__(self, "velocity", _vec3(self.velocity, f"{what} velocity (m/s)"))
        object.__setattr__(self, "velocity_sd", _finite(self.velocity_sd, f"{what} velocity_sd (m/s)", 0.0))

    @property
    def min_radius(self) -> float:
        return self.radius * (1.0 - self.radius_clip * self.radius_sd)

    @property
    def max_radius(self) -> float:
        return self.radius * (1.0 + self.radius_clip * self.radius_sd)

    def radius_scale(self, rng: np.random.Generator, k: int) -> np.ndarray:
        """k scale factors from N(1, radius_sd) truncated at +- radius_clip sd."""
        if self.radius_sd == 0.0:
            return np.ones(k)
        out = rng.normal(1.0, self.radius_sd, k)
        lo, hi = 1.0 - self.radius_clip * self.radius_sd, 1.0 + self.radius_clip * self.radius_sd
        bad = (out < lo) | (out > hi)
        while bad.any():
            out[bad] = rng.normal(1.0, self.radius_sd, int(bad.sum()))
            bad = (out < lo) | (out > hi)
        return out

    def to_dict(self) -> dict:
        return {"species": self.species, "rate": self.rate, "radius": self.radius,
                "radius_sd": self.radius_sd, "radius_clip": self.radius_clip,
                "velocity": list(self.velocity), "velocity_sd": self.velocity_sd}


@dataclass(frozen=True)
class Insertion:
    """Particles to add: pos (k, 3) m, radius (k) m, species (k), vel (k, 3) m/s, omega (k, 3) rad/s."""

    pos: np.ndarray
    radius: np.ndarray
    species: np.ndarray
    vel: np.ndarray
    omega: np.ndarray

    def __len__(self):
        return int(self.radius.shape[0])

    def to_dict(self) -> dict:
        return {"pos": self.pos.tolist(), "radius": self.radius.tolist(),
                "species": [s.item() if hasattr(s, "item") else s for s in self.species],
                "vel": self.vel.tolist(), "omega": self.omega.tolist()}


@dataclass
class Factory:
    """Insert ``feeds`` inside the box ``lo``..``hi`` (m) between ``start`` and ``stop`` (s).

    arrival: "steady" (the expected count rate*dt is accumulated and whole particles are
    released, so n(t) = floor(rate t) exactly) or "poisson" (counts ~ Poisson(rate*dt)).
    max_attempts: random placements tried per particle before it waits in the backlog.
    walls: walls (simcore.walls objects) the new spheres must not touch, e.g. a sieve or
    a chute crossing the box; checked at the insertion time with the walls' motion.
    """

    lo: tuple
    hi: tuple
    feeds: tuple
    start: float = 0.0
    stop: float = math.inf
    arrival: str = "steady"
    max_attempts: int = 50
    name: str = "factory"
    walls: tuple = ()
    _wallset: WallSet = field(init=False, repr=False)
    _owed: np.ndarray = field(init=False, repr=False)
    _backlog: np.ndarray = field(init=False, repr=False)
    _inserted: np.ndarray = field(init=False, repr=False)
    _pend_feed: np.ndarray = field(init=False, repr=False)
    _pend_r: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.lo = _vec3(self.lo, f"factory {self.name!r} lo (m)")
        self.hi = _vec3(self.hi, f"factory {self.name!r} hi (m)")
        if isinstance(self.feeds, Feed):
            self.feeds = (self.feeds,)
        self.feeds = tuple(self.feeds)
        if not self.feeds or not all(isinstance(f, Feed) for f in self.feeds):
            raise SimcoreInputError(f"factory {self.name!r}: feeds must be one or more Feed objects")
        if len({f.species for f in self.feeds}) != len(self.feeds):
            raise SimcoreInputError(f"factory {self.name!r}: a species appears in two feeds: merge them")
        span = np.asarray(self.hi) - np.asarray(self.lo)
        rmax = max(f.max_radius for f in self.feeds)
        if np.any(span < 2.0 * rmax):
            raise SimcoreInputError(
                f"factory {self.name!r}: box {self.lo}..{self.hi} m is narrower than the largest "
                f"particle diameter {2 * rmax:.4g} m on some axis: enlarge the box")
        self.start = _finite(self.start, f"factory {self.name!r} start (s)", 0.0)
        self.stop = float(self.stop)
        if not self.stop > self.start:
            raise SimcoreInputError(f"factory {self.name!r}: stop {self.stop} s must be after start {self.start} s")
        if self.arrival not in _ARRIVALS:
            raise SimcoreInputError(f"factory {self.name!r}: arrival {self.arrival!r} is unknown: use {_ARRIVALS}")
        if int(self.max_attempts) < 1:
            raise SimcoreInputError(f"factory {self.name!r}: max_attempts {self.max_attempts} must be >= 1")
        self.max_attempts = int(self.max_attempts)
        # materials do not matter for the overlap test, so any index will do
        self.walls = tuple(self.walls)
        self._wallset = WallSet(self.walls, lambda name: 0)
        k = len(self.feeds)
        self._owed = np.zeros(k)
        self._backlog = np.zeros(k, dtype=np.int64)
        self._inserted = np.zeros(k, dtype=np.int64)
        self._pend_feed = np.zeros(0, dtype=np.int64)
        self._pend_r = np.zeros(0)

    @property
    def min_radius(self) -> float:
        """Smallest radius this factory can make (m), for the engine's time step."""
        return min(f.min_radius for f in self.feeds)

    @property
    def max_radius(self) -> float:
        """Largest radius this factory can make (m), for the engine's neighbour skin."""
        return max(f.max_radius for f in self.feeds)

    @property
    def inserted(self) -> dict:
        """Particles inserted so far, per species."""
        return {f.species: int(n) for f, n in zip(self.feeds, self._inserted)}

    @property
    def backlog(self) -> dict:
        """Particles due but not yet placed (no free room in the box), per species."""
        return {f.species: int(n) for f, n in zip(self.feeds, self._backlog)}

    def _count_due(self, t_from: float, t_to: float, rng) -> np.ndarray:
        dt = max(0.0, min(t_to, self.stop) - max(t_from, self.start))
        rates = np.array([f.rate for f in self.feeds])
        if dt == 0.0:
            return np.zeros(len(self.feeds), dtype=np.int64)
        if self.arrival == "poisson":
            return rng.poisson(rates * dt).astype(np.int64)
        self._owed += rates * dt
        # a relative epsilon so that 135/s over 1000 steps of 1 ms gives exactly 135
        n = np.floor(self._owed + 1e-9 * np.maximum(1.0, self._owed)).astype(np.int64)
        self._owed -= n
        return n

    def due(self, t_from, t_to, rng, pos, radius, active) -> Insertion | None:
        """New particles for the interval (t_from, t_to] (s), or None when nothing is due."""
        if not t_to >= t_from:
            raise SimcoreInputError(f"factory {self.name!r}: t_to {t_to} s is before t_from {t_from} s")
        due = self._count_due(float(t_from), float(t_to), rng)
        if due.sum():
            # radii are drawn once, when a particle falls due, and kept while it waits, so
            # a crowded box does not bias the size distribution towards small spheres
            new = rng.permutation(np.repeat(np.arange(len(self.feeds)), due))
            new_r = np.array([self.feeds[k].radius for k in new])
            for k, feed in enumerate(self.feeds):
                sel = new == k
                new_r[sel] *= feed.radius_scale(rng, int(sel.sum()))
            self._pend_feed = np.concatenate([self._pend_feed, new])
            self._pend_r = np.concatenate([self._pend_r, new_r])
            self._backlog += due
        if self._pend_feed.size == 0:
            return None
        order = self._pend_feed[:MAX_BATCH]
        radii = self._pend_r[:MAX_BATCH]
        lo = np.asarray(self.lo)
        hi = np.asarray(self.hi)
        rmax_new = max(f.max_radius for f in self.feeds)
        pos = np.asarray(pos, dtype=float).reshape(-1, 3)
        radius = np.asarray(radius, dtype=float).reshape(-1)
        alive = np.asarray(active, dtype=bool).reshape(-1)
        if pos.shape[0]:
            reach = (radius[alive].max() if alive.any() else 0.0) + rmax_new
            near = alive & np.all((pos > lo - reach) & (pos < hi + reach), axis=1)
            others_pos = pos[near]
            others_r = radius[near]
        else:
            others_pos = np.zeros((0, 3))
            others_r = np.zeros(0)
        unit = rng.random((order.size, self.max_attempts, 3))
        cand = lo + radii[:, None, None] + unit * (hi - lo - 2.0 * radii[:, None, None])
        reach = rmax_new + (others_r.max() if others_r.size else 0.0)
        cell = max(reach, float((hi - lo).max()) / 64.0)
        dims = np.maximum(1, np.ceil((hi - lo) / cell)).astype(np.int64)
        ws = self._wallset
        chosen = _place(cand, radii, np.ascontiguousarray(others_pos), np.ascontiguousarray(others_r),
                        lo, cell, dims, ws.kinds, ws.params, ws.tris, ws.tri_start, float(t_to))
        ok = chosen >= 0
        keep = np.concatenate([~ok, np.ones(self._pend_feed.size - order.size, dtype=bool)])
        self._pend_feed = self._pend_feed[keep]
        self._pend_r = self._pend_r[keep]
        if not ok.any():
            return None
        feeds_idx = order[ok]
        np.subtract.at(self._backlog, feeds_idx, 1)
        np.add.at(self._inserted, feeds_idx, 1)
        placed_pos = cand[np.flatnonzero(ok), chosen[ok]]
        vel = np.empty((feeds_idx.size, 3))
        for k, f in enumerate(self.feeds):
            sel = feeds_idx == k
            vel[sel] = f.velocity
            if f.velocity_sd > 0.0:
                vel[sel] += rng.normal(0.0, f.velocity_sd, (int(sel.sum()), 3))
        species = np.asarray([self.feeds[k].species for k in feeds_idx])
        return Insertion(placed_pos, radii[ok], species, vel, np.zeros((feeds_idx.size, 3)))

    def to_dict(self) -> dict:
        return {"name": self.name, "lo": list(self.lo), "hi": list(self.hi), "start": self.start,
                "stop": self.stop if math.isfinite(self.stop) else None, "arrival": self.arrival,
                "max_attempts": self.max_attempts, "walls": [w.to_dict() for w in self.walls],
                "feeds": [f.to_dict() for f in self.feeds]}
