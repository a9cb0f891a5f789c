"""Rigid multi-sphere clumps in the engine: ``ClumpSimulation`` and the clump factory.

A clump (simcore.clumps.ClumpTemplate: principal-frame sphere offsets, union volume and
inertia) becomes a rigid body whose spheres are ordinary spheres of the engine's
ParticleState, so the neighbour search, the contact laws and the walls work unchanged.
Per step, in the engine's one stepper (simcore.simulation.advance) with the body hooks of
simcore.clump_kernels: the engine's half-list force pass on every sphere (pairs of spheres
of one body are never in the lists); each body gathers F = sum f_s and
T = sum (x_s - X) x f_s + tau_s from its own spheres, plus M g and the air at its centre;
translation by velocity Verlet, rotation by kicks of the space-frame angular momentum L
and the implicit-midpoint exponential-map drift of simcore.rigid (|q| = 1 kept); then the
spheres are placed at X + R r_s with velocities v + w x R r_s and spin w. Air drag acts at
the centre of mass, from the projected area for the body's current orientation and C_d at
the Reynolds number of the volume-equivalent sphere (simcore.clump_kernels.clump_drag).

Absorbing or losing one sphere of a clump (a sensor outlet, the domain box) removes the
whole clump at the same event.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simcore.clumps import ClumpTemplate
from simcore.errors import SimcoreInputError
from simcore.factory import Factory, Feed
from simcore.rigid import quat_to_matrix, random_quaternions
from simcore.simulation import Simulation

_BODY_VEC = ("com", "vel", "angmom", "moments", "shadow", "force", "torque")
_BODY_SCALAR = ("mass", "r_eq", "volume", "drag", "scale")
_BODY_INT = ("first", "count", "species", "ids")


class ClumpBodies:
    """Rigid bodies: com (m), vel (m/s), quat (w, x, y, z), angmom (space-frame L, kg m^2/s),
    moments (principal inertia, kg m^2), shadow (projected areas along the principal axes,
    m^2), mass (kg), r_eq (volume-equivalent radius, m), volume (m^3), drag (drag factor),
    scale (size factor of its template), first/count (its sphere slots), species, ids,
    active, template (index into ``templates``)."""

    # created by _alloc (setattr over _BODY_VEC, _BODY_SCALAR, _BODY_INT), declared here for
    # the type checker
    com: np.ndarray
    vel: np.ndarray
    angmom: np.ndarray
    moments: np.ndarray
    shadow: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    mass: np.ndarray
    r_eq: np.ndarray
    volume: np.ndarray
    drag: np.ndarray
    scale: np.ndarray
    first: np.ndarray
    count: np.ndarray
    species: np.ndarray
    ids: np.ndarray
    template: np.ndarray
    quat: np.ndarray
    active: np.ndarray

    def __init__(self, capacity: int = 16):
        self.n = 0
        self.next_id = 0
        self.templates: list[ClumpTemplate] = []
        self._alloc(max(4, capacity))

    def _alloc(self, cap: int) -> None:
        old = {k: getattr(self, k) for k in _BODY_VEC + _BODY_SCALAR + _BODY_INT + ("quat", "active", "template")
               if hasattr(self, k)}
        for k in _BODY_VEC:
            setattr(self, k, np.zeros((cap, 3)))
        for k in _BODY_SCALAR:
            setattr(self, k, np.zeros(cap))
        for k in _BODY_INT + ("template",):
            setattr(self, k, np.zeros(cap, dtype=np.int64))
        self.quat = np.zeros((cap, 4))
        self.active = np.zeros(cap, dtype=np.bool_)
        for k, a in old.items():
            getattr(self, k)[: self.n] = a[: self.n]
        self.capacity = cap

    def reserve(self, k: int) -> np.ndarray:
        while self.n + k > self.capacity:
            self._alloc(2 * self.capacity)
        out = np.arange(self.n, self.n + k)
        self.n += k
        return out

    def kernel_args(self, offset) -> tuple:
        """The bodies as the stepper takes them (order unpacked in simcore.clump_kernels);
        ``offset`` (capacity, 3) m: each sphere's centre in its body's principal frame."""
        return (self.n, self.active, self.first, self.count, self.com, self.vel, self.quat, self.angmom,
                self.moments, self.mass, self.shadow, self.r_eq, self.volume, self.drag, self.force, self.torque,
                offset)

    def omega(self) -> np.ndarray:
        """Space-frame angular velocities (rad/s) of the bodies in use, (n, 3)."""
        out = np.zeros((self.n, 3))
        for b in range(self.n):
            r = quat_to_matrix(self.quat[b])
            out[b] = r @ ((r.T @ self.angmom[b]) / self.moments[b])
        return out

    def kinetic_energy(self) -> float:
        a = self.active[: self.n]
        w = self.omega()
        trans = 0.5 * np.sum(self.mass[: self.n][a] * np.sum(self.vel[: self.n][a] ** 2, axis=1))
        rot = 0.5 * np.sum(np.sum(w[a] * self.angmom[: self.n][a], axis=1))
        return float(trans + rot)


@dataclass(frozen=True)
class ClumpFeed:
    """One clump species fed by a ClumpFactory.

    species: name registered in the simulation; template: its shape at scale 1; rate:
    clumps/s (> 0); scale_sd: sd of the size factor, drawn from N(1, scale_sd) truncated
    at +- 3 sd (seed 001_b091061a7b36a639.txt: normally distributed straw size; the
    spheres' spacing scales with the size, as in the seed); velocity: initial m/s.
    """

    species: str
    template: ClumpTemplate
    rate: float
    scale_sd: float = 0.0
    velocity: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if not isinstance(self.template, ClumpTemplate):
            raise SimcoreInputError(f"clump feed {self.species!r}: template must be a ClumpTemplate, "
                                    f"got {self.template!r}")
        if not (0.0 <= float(self.scale_sd) < 1.0 / 3.0):
            raise SimcoreInputError(f"clump feed {self.species!r}: scale_sd {self.scale_sd!r} must be in "
                                    "[0, 1/3) (a 3-sd truncated scale must stay > 0)")


class ClumpFactory:
    """Insert clumps of ``feeds`` (ClumpFeed) in the box lo..hi (m) between start and stop (s),
    at random orientations, without overlap: placement is simcore.factory.Factory's, on
    each clump's bounding sphere (so the box must hold a bounding sphere)."""

    def __init__(self, lo, hi, feeds, start: float = 0.0, stop: float = math.inf, arrival: str = "steady",
                 name: str = "clump_factory"):
        feeds = (feeds,) if isinstance(feeds, ClumpFeed) else tuple(feeds)
        if not feeds or not all(isinstance(f, ClumpFeed) for f in feeds):
            raise SimcoreInputError(f"clump factory {name!r}: feeds must be ClumpFeed objects")
        self.feeds = feeds
        self.name = name
        self._by_species = {f.species: f for f in feeds}
        self._placer = Factory(lo, hi, tuple(Feed(f.species, f.rate, f.template.bounding_radius,
                                                  radius_sd=f.scale_sd, velocity=f.velocity) for f in feeds),
                               start=start, stop=stop, arrival=arrival, name=name)

    @property
    def min_radius(self) -> float:
        """Smallest sphere radius (m) it can make, for the time step."""
        return min(float(f.template.radii.min()) * (1 - 3 * f.scale_sd) for f in self.feeds)

    @property
    def max_radius(self) -> float:
        """Largest sphere radius (m) it can make, for the neighbour skin."""
        return max(float(f.template.radii.max()) * (1 + 3 * f.scale_sd) for f in self.feeds)

    @property
    def inserted(self) -> dict:
        return self._placer.inserted

    def due(self, t_from, t_to, rng, pos, radius, active):
        """The sphere-factory protocol: a plain Simulation cannot make clumps."""
        raise SimcoreInputError(f"clump factory {self.name!r} feeds clumps: add it to a "
                                "simcore.clump_sim.ClumpSimulation, not a Simulation")

    def due_clumps(self, t_from, t_to, rng, pos, radius, active):
        """[(species, template, scale (k,), pos (k,3), quat (k,4), vel (k,3))] for the interval."""
        new = self._placer.due(t_from, t_to, rng, pos, radius, active)
        if new is None or len(new) == 0:
            return []
        out = []
        species = np.asarray(new.species)
        for sp, feed in self._by_species.items():
            sel = np.flatnonzero(species == sp)
            if sel.size == 0:
                continue
            scale = new.radius[sel] / feed.template.bounding_radius
            out.append((sp, feed.template, scale, new.pos[sel], random_quaternions(rng, sel.size), new.vel[sel]))
        return out

    def to_dict(self) -> dict:
        d = self._placer.to_dict()
        d["templates"] = {f.species: f.template.name for f in self.feeds}
        return d


def _quat_array(quat, k):
    if quat is None:
        q = np.zeros((k, 4))
        q[:, 0] = 1.0
        return q
    q = np.asarray(quat, dtype=float).reshape(-1, 4)
    if q.shape[0] == 1 and k > 1:
        q = np.repeat(q, k, axis=0)
    if q.shape != (k, 4) or not np.all(np.isfinite(q)):
        raise SimcoreInputError(f"quat must be (w, x, y, z) per clump, {k} of them, finite; got shape {q.shape}")
    norm = np.linalg.norm(q, axis=1)
    if np.any(norm < 1e-12):
        raise SimcoreInputError("quat: a zero quaternion is not an orientation; use (1, 0, 0, 0) for none")
    return q / norm[:, None]


class ClumpSimulation(Simulation):
    """A Simulation with rigid multi-sphere clumps beside free spheres (same arguments).

    ``add_clumps(template, pos, quat, species, vel, omega, scale)`` adds bodies; a
    ClumpFactory passed to ``add_factory`` feeds them. ``bodies()`` returns their state.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.bodies_state = ClumpBodies()
        self._offset = np.zeros((self.state.capacity, 3))
        self.clumps_lost = 0       # clumps removed because a sphere left the domain
        self.clumps_absorbed = 0   # clumps removed because a sensor absorbed a sphere

    # ---------------------------------------------------------------- building
    def _grow_engine_arrays(self) -> None:
        super()._grow_engine_arrays()
        cap = self.state.capacity
        old = self._offset.shape[0]
        if cap > old:
            o = np.zeros((cap, 3))
            o[:old] = self._offset
            self._offset = o

    def add_clumps(self, template: ClumpTemplate, pos, quat=None, species="grain", vel=None, omega=None,
                   scale=None) -> np.ndarray:
        """Add clumps of ``template`` with centres of mass at pos (k, 3) m, orientations
        quat (k, 4) (w, x, y, z; body -> space; None: the principal axes along x, y, z),
        velocity vel (k, 3) m/s, space-frame angular velocity omega (k, 3) rad/s, size
        factors scale (k or scalar; None: 1). Returns the body ids."""
        if not isinstance(template, ClumpTemplate):
            raise SimcoreInputError(f"add_clumps: template must be a simcore.clumps.ClumpTemplate, got {template!r}")
        pos = np.asarray(pos, dtype=float).reshape(-1, 3)
        k = pos.shape[0]
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        q = _quat_array(quat, k)
        vel = np.zeros((k, 3)) if vel is None else np.asarray(vel, dtype=float).reshape(k, 3)
        omega = np.zeros((k, 3)) if omega is None else np.asarray(omega, dtype=float).reshape(k, 3)
        scale = np.ones(k) if scale is None else np.broadcast_to(np.asarray(scale, dtype=float), (k,))
        for what, arr in (("position (m)", pos), ("velocity (m/s)", vel), ("angular velocity (rad/s)", omega),
                          ("scale", scale)):
            if not np.all(np.isfinite(arr)):
                raise SimcoreInputError(f"add_clumps: {what} is not finite")
        if np.any(scale <= 0):
            raise SimcoreInputError(f"add_clumps: scale factors must be > 0, got min {scale.min()}")
        sid = self.species_id(species)
        mat = self._species_material[sid]
        density = self.materials.materials[mat].density
        bs = self.bodies_state
        t_idx = len(bs.templates)
        bs.templates.append(template)
        m_sph = template.n_spheres
        ids = np.empty(k, dtype=np.int64)
        for i in range(k):
            c = float(scale[i])
            r = quat_to_matrix(q[i])
            offs = template.offsets * c
            centres = pos[i] + offs @ r.T
            mass = template.volume * c ** 3 * density
            moments = template.inertia_per_density * c ** 5 * density
            w = omega[i]
            angmom = r @ (moments * (r.T @ w))
            rs = r @ offs.T
            sph_vel = vel[i] + np.cross(w, rs.T)
            n_before = self.state.n
            super().add_particles(centres, template.radii * c, sid, sph_vel, np.repeat(w[None], m_sph, 0),
                                  drag_factor=np.zeros(m_sph))
            slots = np.arange(n_before, n_before + m_sph)
            st = self.state
            st.mass[slots] = mass
            st.inv_mass[slots] = 1.0 / mass
            st.inertia[slots] = float(moments.min())
            st.inv_inertia[slots] = 1.0 / float(moments.min())
            b = int(bs.reserve(1)[0])
            st.body[slots] = b
            self._offset[slots] = offs
            bs.com[b] = pos[i]
            bs.vel[b] = vel[i]
            bs.quat[b] = q[i]
            bs.angmom[b] = angmom
            bs.moments[b] = moments
            bs.shadow[b] = template.shadow_areas * c * c
            bs.mass[b] = mass
            bs.volume[b] = template.volume * c ** 3
            bs.r_eq[b] = template.equivalent_radius * c
            bs.drag[b] = self._species_drag[sid]
            bs.scale[b] = c
            bs.first[b] = n_before
            bs.count[b] = m_sph
            bs.species[b] = sid
            bs.template[b] = t_idx
            bs.ids[b] = bs.next_id
            bs.active[b] = True
            ids[i] = bs.next_id
            bs.next_id += 1
        return ids

    # ---------------------------------------------------------------- events
    def _sync_bodies(self) -> int:
        """Deactivate every clump with a sphere that an event deactivated; returns how many."""
        bs = self.bodies_state
        st = self.state
        if bs.n == 0:
            return 0
        body = self._body_of[: st.n]
        gone = (body >= 0) & ~st.active[: st.n]
        hit = np.zeros(bs.n, dtype=bool)
        hit[body[gone]] = True
        hit &= bs.active[: bs.n]
        idx = np.flatnonzero(hit)
        for b in idx:
            st.deactivate(np.arange(bs.first[b], bs.first[b] + bs.count[b]))
        bs.active[idx] = False
        bs.vel[idx] = 0.0
        bs.angmom[idx] = 0.0
        if idx.size:
            self._forces_valid = False
        return int(idx.size)

    def _insert(self, t_from: float, t_to: float) -> int:
        total = 0
        plain = [f for f in self.factories if not isinstance(f, ClumpFactory)]
        clumpy = [f for f in self.factories if isinstance(f, ClumpFactory)]
        saved = self.factories
        try:
            self.factories = plain
            total += super()._insert(t_from, t_to)
        finally:
            self.factories = saved
        for f in clumpy:
            st = self.state
            for sp, template, scale, pos, quat, vel in f.due_clumps(t_from, t_to, self.rng, st.pos[: st.n],
                                                                    st.radius[: st.n], st.active[: st.n]):
                self.add_clumps(template, pos, quat, sp, vel, None, scale)
                total += len(pos)
        return total

    # ---------------------------------------------------------------- running
    def _bodies(self) -> tuple:
        """The bodies group of the engine's stepper (its body-stage hooks step the clumps)."""
        return self.bodies_state.kernel_args(self._offset)

    @property
    def _body_of(self) -> np.ndarray:
        """Body of each sphere slot (-1: free sphere), over the whole capacity."""
        return self.state.body

    def _after_drop(self) -> None:
        self.clumps_lost += self._sync_bodies()

    def _after_sample(self) -> None:
        self.clumps_absorbed += self._sync_bodies()

    # ---------------------------------------------------------------- results
    def bodies(self, active_only: bool = True) -> dict:
        """Copies of the clump arrays (SI units): id, species, template (name), com, vel,
        omega (space frame), quat, axis (the body's principal x axis in space), mass, scale."""
        bs = self.bodies_state
        sel = np.flatnonzero(bs.active[: bs.n]) if active_only else np.arange(bs.n)
        quat = bs.quat[sel].copy()
        axis = np.array([quat_to_matrix(q)[:, 0] for q in quat]).reshape(-1, 3)
        return {"id": bs.ids[sel].copy(),
                "species": np.array([self.species_names[s] for s in bs.species[sel]], dtype=object),
                "template": np.array([bs.templates[t].name for t in bs.template[sel]], dtype=object),
                "com": bs.com[sel].copy(), "vel": bs.vel[sel].copy(), "omega": bs.omega()[sel],
                "quat": quat, "axis": axis, "mass": bs.mass[sel].copy(), "scale": bs.scale[sel].copy(),
                "active": bs.active[sel].copy()}

    def free_sphere_mask(self) -> np.ndarray:
        """True for slots that are free spheres (not part of a clump), over 0..n-1."""
        return self._body_of[: self.state.n] < 0

    def kinetic_energy(self) -> float:
        """Free spheres plus clumps (rigid-body translation and rotation), J."""
        st = self.state
        a = st.active[: st.n] & self.free_sphere_mask()
        v2 = np.sum(st.vel[: st.n][a] ** 2, axis=1)
        w2 = np.sum(st.omega[: st.n][a] ** 2, axis=1)
        free = 0.5 * np.sum(st.mass[: st.n][a] * v2) + 0.5 * np.sum(st.inertia[: st.n][a] * w2)
        return float(free + self.bodies_state.kinetic_energy())


__all__ = ["ClumpSimulation", "ClumpFactory", "ClumpFeed", "ClumpBodies"]
