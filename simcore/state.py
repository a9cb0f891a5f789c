"""Particle arrays: flat float64/int64 arrays in SI units, owned by ``ParticleState``.

Slots ``0..n-1`` are in use; ``active`` says which of them are alive (an absorbed or lost
particle stays in its slot, inactive, so indices held by sensors stay valid during a run).
Capacity grows by doubling. Layout and meaning are the contract of
docs/simcore_interfaces.md.
"""

from __future__ import annotations

import math

import numpy as np

from simcore.errors import SimcoreInputError

_VEC = ("pos", "vel", "omega", "force", "torque", "external_force", "external_torque")
_SCALAR = ("radius", "mass", "inv_mass", "inertia", "inv_inertia", "drag_factor", "contact_force")
_INT = ("species", "material", "ids", "body")


class ParticleState:
    """Spheres: pos (m), vel (m/s), omega (rad/s), force (N), torque (N m),
    external_force (N) and external_torque (N m) added to each sphere's force every step
    (zero unless a coupling such as CFD-DEM drag sets them), radius (m),
    mass (kg), inertia (kg m^2, 2/5 m r^2), inv_mass, inv_inertia, drag_factor (-),
    contact_force (N, sum of the normal-force magnitudes |F_n| of its contacts at the last step), species,
    material, ids, body (int64: the rigid body of a clump sphere, -1 for a free sphere),
    active (bool)."""

    # created by _alloc (setattr over _VEC, _SCALAR, _INT), declared here for the type checker
    pos: np.ndarray
    vel: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    external_force: np.ndarray
    external_torque: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inv_mass: np.ndarray
    inertia: np.ndarray
    inv_inertia: np.ndarray
    drag_factor: np.ndarray
    contact_force: np.ndarray
    species: np.ndarray
    material: np.ndarray
    ids: np.ndarray
    body: np.ndarray
    active: np.ndarray

    def __init__(self, capacity: int = 64):
        self.n = 0
        self.next_id = 0
        self._alloc(max(8, int(capacity)))

    def _alloc(self, cap: int) -> None:
        old = {k: getattr(self, k) for k in _VEC + _SCALAR + _INT + ("active",) if hasattr(self, k)}
        for k in _VEC:
            setattr(self, k, np.zeros((cap, 3)))
        for k in _SCALAR:
            setattr(self, k, np.zeros(cap))
        for k in _INT:
            setattr(self, k, np.zeros(cap, dtype=np.int64))
        self.active = np.zeros(cap, dtype=np.bool_)
        for k, arr in old.items():
            getattr(self, k)[: self.n] = arr[: self.n]
        self.capacity = cap

    @property
    def n_active(self) -> int:
        return int(np.count_nonzero(self.active[: self.n]))

    def add(self, pos, radius, density, species, material, vel=None, omega=None, drag_factor=None) -> np.ndarray:
        """Append k spheres; mass and inertia from ``density`` (kg/m^3, per sphere).
        Returns their slots."""
        pos = np.asarray(pos, dtype=float).reshape(-1, 3)
        k = pos.shape[0]
        radius = np.broadcast_to(np.asarray(radius, dtype=float), (k,)).copy()
        density = np.broadcast_to(np.asarray(density, dtype=float), (k,))
        vel = np.zeros((k, 3)) if vel is None else np.asarray(vel, dtype=float).reshape(k, 3)
        omega = np.zeros((k, 3)) if omega is None else np.asarray(omega, dtype=float).reshape(k, 3)
        drag = np.ones(k) if drag_factor is None else np.broadcast_to(np.asarray(drag_factor, dtype=float), (k,))
        for what, arr in (("position (m)", pos), ("velocity (m/s)", vel), ("angular velocity (rad/s)", omega)):
            if not np.all(np.isfinite(arr)):
                bad = int(np.argwhere(~np.isfinite(arr))[0][0])
                raise SimcoreInputError(f"particle {bad}: {what} {arr[bad].tolist()} is not finite")
        if np.any(~(radius > 0)) or not np.all(np.isfinite(radius)):
            bad = int(np.argwhere(~(radius > 0) | ~np.isfinite(radius))[0][0])
            raise SimcoreInputError(f"particle {bad}: radius {radius[bad]!r} m must be > 0 and finite")
        if np.any(drag < 0) or not np.all(np.isfinite(drag)):
            raise SimcoreInputError("drag_factor must be finite and >= 0 (1 for a sphere)")
        if self.n + k > self.capacity:
            # doubling for a trickle of insertions, an exact fit for one big batch
            self._alloc(max(2 * self.capacity, self.n + k))
        s = slice(self.n, self.n + k)
        mass = density * (4.0 / 3.0) * math.pi * radius ** 3
        self.pos[s] = pos
        self.vel[s] = vel
        self.omega[s] = omega
        self.force[s] = 0.0
        self.torque[s] = 0.0
        self.external_force[s] = 0.0
        self.external_torque[s] = 0.0
        self.radius[s] = radius
        self.mass[s] = mass
        self.inv_mass[s] = 1.0 / mass
        self.inertia[s] = 0.4 * mass * radius ** 2
        self.inv_inertia[s] = 1.0 / self.inertia[s]
        self.drag_factor[s] = drag
        self.contact_force[s] = 0.0
        self.species[s] = species
        self.material[s] = material
        self.ids[s] = np.arange(self.next_id, self.next_id + k)
        self.body[s] = -1
        self.active[s] = True
        self.next_id += k
        self.n += k
        return np.arange(s.start, s.stop)

    def deactivate(self, slots) -> None:
        slots = np.asarray(slots, dtype=np.int64)
        if slots.size:
            self.active[slots] = False
            self.vel[slots] = 0.0
            self.omega[slots] = 0.0
            self.external_force[slots] = 0.0
            self.external_torque[slots] = 0.0

    def kernel_args(self) -> tuple:
        """The arrays as the engine's kernels take them (one tuple; order fixed here and
        unpacked by simcore.forces and simcore.integrate)."""
        return (self.active, self.pos, self.vel, self.omega, self.force, self.torque, self.radius, self.mass,
                self.inv_mass, self.inertia, self.inv_inertia, self.material, self.drag_factor, self.contact_force,
                self.external_force, self.external_torque, self.body)

    def kinetic_energy(self) -> float:
        """Translational + rotational kinetic energy of the active spheres (J)."""
        a = self.active[: self.n]
        v2 = np.sum(self.vel[: self.n][a] ** 2, axis=1)
        w2 = np.sum(self.omega[: self.n][a] ** 2, axis=1)
        return float(0.5 * np.sum(self.mass[: self.n][a] * v2) + 0.5 * np.sum(self.inertia[: self.n][a] * w2))

    def nbytes(self) -> int:
        return sum(getattr(self, k).nbytes for k in _VEC + _SCALAR + _INT + ("active",))
