"""Sensors: regions that count what enters them, and time series of the particle bed.

The engine calls ``sample(t, state)`` at each event (docs/simcore_interfaces.md); a sensor
reads the ``ParticleState`` (``n``, ``pos``, ``vel``, ``omega``, ``mass``, ``inertia``,
``radius``, ``species``, ``ids``, ``active``, ``contact_force``) and may return slots for
the engine to deactivate (an absorbing outlet).

- ``BoxRegion``: counts particles (and their mass) by species the first time their centre
  is inside the box, with the entry time; ``absorbing=True`` makes it an outlet (what
  enters is removed), as the two outlets of the rice winnower source that define the
  removal rate. ``bin_row`` splits a box into a row of bins along one axis.
- ``TimeSeries``: per species, mean velocity and speed, mean contact force (the "average
  impact" of the vibrating-screen source) and kinetic energy.
- ``Exits``: the ways out of a device as half-spaces (through the sieve, over the tail,
  blown out of the top, below a splitter): each particle is removed by the first it
  reaches, with the time and, where asked, the point where it crossed; clumps count once.

Results are frozen dataclasses with ``to_dict()`` and ``to_frame()`` (pandas is imported
only there: simcore itself depends on numpy and numba alone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simcore.errors import SimcoreInputError
from simcore.motion import _vec3


def _names(species: np.ndarray, species_names):
    if species_names is None:
        return species
    try:
        return np.asarray([species_names[int(s)] for s in species], dtype=object)
    except (IndexError, KeyError):
        raise SimcoreInputError(
            f"species_names {species_names!r} has no name for some species id in {sorted(set(species.tolist()))}"
        ) from None


def _box(lo, hi, what):
    lo = np.asarray(_vec3(lo, f"{what} lo (m)"))
    hi = np.asarray(_vec3(hi, f"{what} hi (m)"))
    if np.any(hi <= lo):
        raise SimcoreInputError(f"{what}: hi {tuple(hi)} must exceed lo {tuple(lo)} on every axis (m)")
    return lo, hi


def _inside(pos, lo, hi):
    return np.all((pos >= lo) & (pos <= hi), axis=1)


def entry_time(t, t_prev, pos, vel, lo, hi):
    """When each particle (centre pos, velocity vel, now inside lo..hi) entered the box.

    The straight line through pos with velocity vel is followed backwards to the box
    boundary; the result is never earlier than t_prev (the previous sample) nor later than
    t. Exact for straight-line motion between samples.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        back = np.where(vel > 0, (pos - lo) / vel, np.where(vel < 0, (hi - pos) / -vel, np.inf))
    s = back.min(axis=1)
    return np.clip(t - s, t_prev, t)


@dataclass(frozen=True)
class RegionResult:
    """What entered a region: one row per particle, in order of entry.

    ids: particle ids; species: species ids; mass (kg); radius (m); t_entry (s, estimated by
    linear back-extrapolation between samples); absorbing: whether the region removed them.
    """

    name: str
    lo: tuple
    hi: tuple
    absorbing: bool
    ids: np.ndarray
    species: np.ndarray
    mass: np.ndarray
    radius: np.ndarray
    t_entry: np.ndarray

    def counts(self, species_names=None) -> dict:
        """{species: (count, mass kg)} of everything that entered."""
        keys = _names(self.species, species_names)
        out = {}
        for key in dict.fromkeys(keys.tolist()):
            sel = keys == key
            out[key] = (int(sel.sum()), float(self.mass[sel].sum()))
        return out

    def to_frame(self, species_names=None):
        import pandas as pd

        return pd.DataFrame({"region": self.name, "id": self.ids,
                             "species": _names(self.species, species_names), "mass": self.mass,
                             "radius": self.radius, "t_entry": self.t_entry})

    def summary_frame(self, species_names=None):
        """Per species: count, mass (kg), first and last entry time (s)."""
        import pandas as pd

        df = self.to_frame(species_names)
        if df.empty:
            return pd.DataFrame(columns=["region", "species", "count", "mass", "t_first", "t_last"])
        g = df.groupby("species", sort=True)
        out = pd.DataFrame({"count": g.size(), "mass": g["mass"].sum(), "t_first": g["t_entry"].min(),
                            "t_last": g["t_entry"].max()}).reset_index()
        out.insert(0, "region", self.name)
        return out

    def to_dict(self, species_names=None) -> dict:
        return {"name": self.name, "lo": list(self.lo), "hi": list(self.hi), "absorbing": self.absorbing,
                "counts": {str(k): {"count": c, "mass": m} for k, (c, m) in self.counts(species_names).items()},
                "entries": {"id": self.ids.tolist(), "species": self.species.tolist(), "mass": self.mass.tolist(),
                            "radius": self.radius.tolist(), "t_entry": self.t_entry.tolist()}}


class BoxRegion:
    """Axis-aligned box lo..hi (m) counting particles whose centre enters it (once each).

    absorbing: return the slots of what is inside so the engine deactivates them (an
    outlet). Particles inside at the first sample are counted at that sample.
    """

    def __init__(self, lo, hi, name="region", absorbing=False):
        self.name = str(name)
        self.lo, self.hi = _box(lo, hi, f"region {self.name!r}")
        self.absorbing = bool(absorbing)
        self._seen = np.zeros(0, dtype=bool)
        self._rows = []
        self._t_prev = None

    def sample(self, t, state):
        n = int(state.n)
        t = float(t)
        alive = np.asarray(state.active[:n], dtype=bool)
        pos = state.pos[:n]
        inside = alive & _inside(pos, self.lo, self.hi)
        slots = np.flatnonzero(inside)
        t_prev = t if self._t_prev is None else self._t_prev
        self._t_prev = t
        if slots.size == 0:
            return None
        ids = state.ids[slots]
        top = int(ids.max()) + 1
        if top > self._seen.size:
            self._seen = np.concatenate([self._seen, np.zeros(max(top - self._seen.size, self._seen.size), bool)])
        new = ~self._seen[ids]
        if new.any():
            s = slots[new]
            te = entry_time(t, t_prev, pos[s], state.vel[s], self.lo, self.hi)
            self._seen[ids[new]] = True
            self._rows.append((ids[new].copy(), state.species[s].copy(), state.mass[s].copy(),
                               state.radius[s].copy(), te))
        return slots if self.absorbing else None

    def result(self) -> RegionResult:
        cols = list(zip(*self._rows)) if self._rows else [[np.zeros(0, np.int64)]] * 2 + [[np.zeros(0)]] * 3
        ids, species, mass, radius, te = (np.concatenate(c) for c in cols)
        order = np.argsort(te, kind="stable")
        return RegionResult(self.name, tuple(self.lo), tuple(self.hi), self.absorbing, ids[order].astype(np.int64),
                            species[order].astype(np.int64), mass[order], radius[order], te[order])


def outlet(lo, hi, name="outlet") -> BoxRegion:
    """An absorbing BoxRegion: counts and removes what enters."""
    return BoxRegion(lo, hi, name, absorbing=True)


def bin_row(lo, hi, axis, n, prefix="bin", absorbing=False) -> list:
    """n equal BoxRegions splitting lo..hi along axis (0 x, 1 y, 2 z), named prefix_0.."""
    lo, hi = _box(lo, hi, prefix)
    if axis not in (0, 1, 2):
        raise SimcoreInputError(f"{prefix}: axis {axis!r} must be 0 (x), 1 (y) or 2 (z)")
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise SimcoreInputError(f"{prefix}: number of bins {n!r} must be an integer >= 1")
    edges = np.linspace(lo[axis], hi[axis], int(n) + 1)
    out = []
    for k in range(int(n)):
        a, b = lo.copy(), hi.copy()
        a[axis], b[axis] = edges[k], edges[k + 1]
        out.append(BoxRegion(a, b, f"{prefix}_{k}", absorbing))
    return out


@dataclass(frozen=True)
class TimeSeriesResult:
    """One row per (time, species): t (s), species id, n (active particles counted),
    mean_vx/vy/vz (m/s), mean_speed (m/s), mean_contact_force (N, mean over the species'
    particles of their summed normal contact forces |F_n|, the engine's ``contact_force``),
    kinetic_translational and kinetic_rotational (J, sums over the species)."""

    name: str
    columns: dict

    def to_frame(self, species_names=None):
        import pandas as pd

        df = pd.DataFrame(self.columns)
        if species_names is not None and not df.empty:
            df["species"] = _names(df["species"].to_numpy(), species_names)
        return df

    def to_dict(self) -> dict:
        return {"name": self.name, "columns": {k: np.asarray(v).tolist() for k, v in self.columns.items()}}


_TS_COLUMNS = ("t", "species", "n", "mean_vx", "mean_vy", "mean_vz", "mean_speed", "mean_contact_force",
               "kinetic_translational", "kinetic_rotational")


class TimeSeries:
    """Records per-species means of the active particles (optionally only those in lo..hi).

    every: minimum time between records (s); None records at every sample. Species once
    seen keep a row (n = 0, means NaN) after they have all left.
    """

    def __init__(self, name="bed", every=None, lo=None, hi=None):
        self.name = str(name)
        self.every = None if every is None else float(every)
        if self.every is not None and not (self.every > 0 and math.isfinite(self.every)):
            raise SimcoreInputError(f"time series {self.name!r}: every = {every!r} s must be > 0")
        if (lo is None) != (hi is None):
            raise SimcoreInputError(f"time series {self.name!r}: give both lo and hi of the region, or neither")
        self.box = None if lo is None else _box(lo, hi, f"time series {self.name!r}")
        self._rows: dict[str, list[float]] = {k: [] for k in _TS_COLUMNS}
        self._species = np.zeros(0, dtype=np.int64)
        self._t_last = -math.inf

    def sample(self, t, state):
        t = float(t)
        if self.every is not None and t < self._t_last + self.every * (1.0 - 1e-9):
            return None
        self._t_last = t
        n = int(state.n)
        sel = np.asarray(state.active[:n], dtype=bool)
        if self.box is not None:
            sel &= _inside(state.pos[:n], *self.box)
        species = state.species[:n][sel]
        vel = state.vel[:n][sel]
        omega = state.omega[:n][sel]
        mass = state.mass[:n][sel]
        inertia = state.inertia[:n][sel]
        force = getattr(state, "contact_force", None)
        force = np.full(species.size, np.nan) if force is None else force[:n][sel]
        self._species = np.union1d(self._species, species)
        for s in self._species:
            m = species == s
            k = int(m.sum())
            row = self._rows
            row["t"].append(t)
            row["species"].append(int(s))
            row["n"].append(k)
            if k:
                v = vel[m]
                row["mean_vx"].append(float(v[:, 0].mean()))
                row["mean_vy"].append(float(v[:, 1].mean()))
                row["mean_vz"].append(float(v[:, 2].mean()))
                row["mean_speed"].append(float(np.linalg.norm(v, axis=1).mean()))
                row["mean_contact_force"].append(float(force[m].mean()))
                row["kinetic_translational"].append(float(0.5 * (mass[m] * (v * v).sum(axis=1)).sum()))
                w = omega[m]
                row["kinetic_rotational"].append(float(0.5 * (inertia[m] * (w * w).sum(axis=1)).sum()))
            else:
                for key in _TS_COLUMNS[3:8]:
                    row[key].append(math.nan)
                row["kinetic_translational"].append(0.0)
                row["kinetic_rotational"].append(0.0)
        return None

    def result(self) -> TimeSeriesResult:
        cols = {k: np.asarray(v, dtype=np.int64 if k in ("species", "n") else float) for k, v in self._rows.items()}
        return TimeSeriesResult(self.name, cols)


@dataclass(frozen=True)
class Exit:
    """A way out: the half-space pos . normal >= level (normal a unit vector, level in m).
    locate: find the crossing time and point back along the velocity since the plane was
    crossed (exact for straight-line motion); otherwise the position at the sample."""

    name: str
    normal: tuple
    level: float
    locate: bool = False


@dataclass(frozen=True)
class ExitsResult:
    """What left, one row per particle in order of leaving: t (s), id, species, exit
    (index into ``names``), mass (kg), pos (m, (n, 3): the crossing point for located
    exits, else the position at the sample), along (projections of pos, (n, k) m, on the
    sensor's ``along`` axes)."""

    names: tuple
    t: np.ndarray
    ids: np.ndarray
    species: np.ndarray
    exit: np.ndarray
    mass: np.ndarray
    pos: np.ndarray
    along: np.ndarray

    def to_frame(self, species_names=None):
        import pandas as pd

        return pd.DataFrame({"t": self.t, "id": self.ids, "species": _names(self.species, species_names),
                             "exit": [self.names[k] for k in self.exit], "mass": self.mass,
                             "x": self.pos[:, 0], "y": self.pos[:, 1], "z": self.pos[:, 2]})

    def to_dict(self) -> dict:
        return {"names": list(self.names), "t": self.t.tolist(), "id": self.ids.tolist(),
                "species": self.species.tolist(), "exit": self.exit.tolist(), "mass": self.mass.tolist(),
                "pos": self.pos.tolist()}


class Exits:
    """Absorbing exits tested in the order given; a particle in several leaves by the first.

    bodies: a ClumpSimulation whose clumps count as one particle at their centre of mass
    (id, species and mass of the clump; all its spheres removed) beside its free spheres.
    along: axes (unit vectors) on which each particle's position is also recorded, taken
    on the same array as the exit tests (a sieve's along-coordinate, for bins).
    """

    def __init__(self, exits, bodies=None, along=()):
        self.exits = tuple(exits)
        if not self.exits or not all(isinstance(e, Exit) for e in self.exits):
            raise SimcoreInputError(f"exits {exits!r} must be a non-empty sequence of Exit")
        self._normals = [np.asarray(_vec3(e.normal, f"exit {e.name!r} normal")) for e in self.exits]
        self.bodies = bodies
        self.along = [np.asarray(_vec3(a, "along axis")) for a in along]
        self._rows = []

    def _present(self, state):
        """Slots, positions, velocities, ids, species and masses of what can leave."""
        n = int(state.n)
        if self.bodies is None:
            idx = np.flatnonzero(state.active[:n])
            return (idx, state.pos[idx], state.vel[idx], state.ids[idx], state.species[idx], state.mass[idx],
                    None)
        free = np.flatnonzero(state.active[:n] & self.bodies.free_sphere_mask())
        bs = self.bodies.bodies_state
        held = np.flatnonzero(bs.active[: bs.n])
        cat = np.concatenate
        return (free, np.vstack([state.pos[free], bs.com[held]]), np.vstack([state.vel[free], bs.vel[held]]),
                cat([state.ids[free], bs.ids[held]]), cat([state.species[free], bs.species[held]]),
                cat([state.mass[free], bs.mass[held]]), held)

    def sample(self, t, state):
        free, pos, vel, ids, species, mass, held = self._present(state)
        if pos.shape[0] == 0:
            return None
        which = np.full(pos.shape[0], -1, dtype=np.int64)
        depth = np.zeros(pos.shape[0])
        for k, (e, nrm) in enumerate(zip(self.exits, self._normals)):
            d = pos @ nrm - e.level
            hit = (which < 0) & (d >= 0.0)
            which[hit] = k
            depth[hit] = d[hit]
        out = np.flatnonzero(which >= 0)
        if out.size == 0:
            return None
        along = np.stack([pos @ a for a in self.along], axis=1)[out] if self.along else np.zeros((out.size, 0))
        q = pos[out].copy()
        te = np.full(out.size, float(t))
        for j, i in enumerate(out):
            e = self.exits[which[i]]
            speed = float(vel[i] @ self._normals[which[i]])
            if e.locate and speed > 0.0:
                back = depth[i] / speed
                q[j] = pos[i] - back * vel[i]
                te[j] = t - back
        self._rows.append((te, ids[out].copy(), species[out].copy(), which[out], mass[out].copy(), q, along))
        nf = free.size
        slots = [free[out[out < nf]]]
        if held is not None:  # a body that left takes all its spheres with it
            bs = self.bodies.bodies_state
            for i in out[out >= nf]:
                b = held[i - nf]
                slots.append(np.arange(bs.first[b], bs.first[b] + bs.count[b]))
        return np.concatenate(slots).astype(np.int64)

    def result(self) -> ExitsResult:
        k = len(self.along)
        if not self._rows:
            z = np.zeros(0)
            return ExitsResult(tuple(e.name for e in self.exits), z, z.astype(np.int64), z.astype(np.int64),
                               z.astype(np.int64), z, np.zeros((0, 3)), np.zeros((0, k)))
        cols = [np.concatenate(c) for c in zip(*self._rows)]
        return ExitsResult(tuple(e.name for e in self.exits), cols[0], cols[1].astype(np.int64),
                           cols[2].astype(np.int64), cols[3], cols[4], cols[5], cols[6])
