"""Unresolved CFD-DEM coupling: void fraction, drag closures, and the exchange of momentum.

Sub-models in the manner of CFDEMcoupling, each registered by name in one table:

- ``VOID_FRACTION``: how particles give the void fraction eps of each cell. "cell"
  puts each particle's volume in the cell of its centre; "smoothed" (default) spreads
  it to the 2^d nearest cell centres (cloud in cell) and then diffuses it over a length
  of ``smoothing`` particle diameters (3 by default), conserving the solid volume exactly,
  so that a cell smaller than three diameters still sees a smooth eps.
- ``DRAG``: the force on particle i as f_i = K_i (u - v_i), K_i in kg/s:
  "di_felice" (Di Felice 1994, Int. J. Multiphase Flow 20:153), "gidaspow"
  (Gidaspow 1994: Ergun 1952 for eps < 0.8, Wen and Yu 1966 above), "single" (the
  single-particle law of simcore.air, C_d of Schiller and Naumann: the dilute limit).

The volume-averaged equations are Anderson and Jackson's set II (model B of Zhou et al.
2010, J. Fluid Mech. 661:482): the fluid sees the full pressure gradient and the sum of
all fluid-particle forces::

    eps rho (du/dt + u.grad u) = -grad p + eps mu lap u - F,   div(eps u) = 0,
    F = (1/V_cell) sum_i f_i

so that a drag closure here gives the whole interaction force (drag and the buoyancy of
the dynamic pressure gradient); the closures above are written so. An optional
``pressure_gradient`` force -V_p grad p adds the set-I term for dilute grains in a strong
pressure gradient (off by default: in set II it would count the bed's pressure drop twice).

Exchange (every ``interval`` DEM steps, one fluid step of the same length dt): per cell,
K_c = sum K_i / V and S_c = sum K_i v_i / V; the air velocity the particles see is the
implicit partner value u* = (rho eps u + dt S_c) / (rho eps + dt K_c) (stable for any
dt however dense the bed), f_i = K_i (u* - v_i), and the air receives exactly -sum f_i
per cell (two-way; one-way: u* = u and nothing returns). Momentum given to the particles
therefore equals momentum taken from the air to round-off, by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from simcore._numba import FASTMATH, KERNEL, kernel
from simcore.air import CD_SCHILLER_NAUMANN, drag_coefficient
from simcore.errors import SimcoreInputError
from simcore.fluid.grid import G, periodic_copy

DRAG_DI_FELICE, DRAG_GIDASPOW, DRAG_SINGLE = 0, 1, 2
DRAG = {"di_felice": DRAG_DI_FELICE, "gidaspow": DRAG_GIDASPOW, "single": DRAG_SINGLE}
VOID_FRACTION = {"cell": 0, "smoothed": 1}
#: kernels that replace numpy divisions: without fastmath's arcp, which would turn a
#: division by a loop-invariant (the cell volume) into a multiplication by its reciprocal
exact_kernel = numba.njit(**{**KERNEL, "fastmath": (set(FASTMATH) - {"arcp"}) if FASTMATH else False})


# --------------------------------------------------------------------------- closures
@kernel
def drag_k(law, eps, d, rel, rho, mu):
    """K (kg/s) of one sphere of diameter d (m) at void fraction eps and slip speed rel."""
    area = 0.25 * math.pi * d * d
    vol = math.pi * d * d * d / 6.0
    if law == 0:
        # Di Felice (1994): f = 1/2 C_d rho A eps^2 |u - v| (u - v) eps^-chi, C_d of
        # Dallavalle at Re = eps rho d |u - v| / mu, chi = 3.7 - 0.65 exp(-(1.5 - lg Re)^2 / 2)
        re = max(eps * rho * d * rel / mu, 1e-12)
        cd = (0.63 + 4.8 / math.sqrt(re)) ** 2
        chi = 3.7 - 0.65 * math.exp(-0.5 * (1.5 - math.log10(re)) ** 2)
        # Di Felice's f is the drag of set I; the set-II force is f / eps
        return 0.5 * cd * rho * area * eps * rel * eps ** (-chi)
    if law == 1:
        # Gidaspow: set-II force per particle = V beta / (eps (1 - eps)) (u - v)
        if eps < 0.8:
            b = 150.0 * (1.0 - eps) * mu / (eps * d * d) + 1.75 * rho * rel / d   # beta / (1 - eps)
            return vol * b / eps
        re = max(eps * rho * d * rel / mu, 1e-12)
        cd = 24.0 / re * (1.0 + 0.15 * re ** 0.687) if re < 1000.0 else 0.44
        return vol * 0.75 * cd * rho * rel / d * eps ** (-2.65)
    re = max(rho * d * rel / mu, 1e-12)
    return 0.5 * drag_coefficient(CD_SCHILLER_NAUMANN, re, 0.44, 1.0) * rho * area * rel


# --------------------------------------------------------------------------- kernels
@kernel
def _deposit_cic(pos, radius, active, lo, h, g, d0, d1, d2, out):
    """Particle volume to the 2^d nearest cell centres (trilinear weights)."""
    dims = (d0, d1, d2)
    for n in range(pos.shape[0]):
        if not active[n]:
            continue
        vol = 4.0 / 3.0 * math.pi * radius[n] ** 3
        ii = [0, 0, 0]
        ff = [0.0, 0.0, 0.0]
        for b in range(3):
            if dims[b] == 1:
                continue
            x = (pos[n, b] - lo[b]) / h[b] - 0.5 + g[b]
            i0 = int(math.floor(x))
            i0 = min(max(i0, 0), dims[b] - 2)
            ii[b] = i0
            ff[b] = min(max(x - i0, 0.0), 1.0)
        for di in range(2):
            wi = ff[0] if di == 1 else 1.0 - ff[0]
            for dj in range(2):
                wj = ff[1] if dj == 1 else 1.0 - ff[1]
                for dk in range(2 if d2 > 1 else 1):
                    wk = ff[2] if dk == 1 else 1.0 - ff[2]
                    w = wi * wj * wk
                    if w > 0.0:
                        out[((ii[0] + di) * d1 + ii[1] + dj) * d2 + ii[2] + dk] += w * vol


@kernel
def _fluid_neighbours(m, kind, s, size, nbs):
    """The fluid face neighbours of cell m into ``nbs``; returns how many."""
    cnt = 0
    for a in range(3):
        if s[a] == 0:
            continue
        for sg in (-1, 1):
            nb = m + sg * s[a]
            if 0 <= nb < size and kind[nb] == 0:
                nbs[cnt] = nb
                cnt += 1
    return cnt


@kernel
def _fold_to_fluid(kind, s, out):
    """Move volume deposited in non-fluid cells to their fluid neighbours (conserving it)."""
    nbs = np.empty(6, np.int64)
    for m in range(out.shape[0]):
        if kind[m] == 0 or out[m] == 0.0:
            continue
        cnt = _fluid_neighbours(m, kind, s, out.shape[0], nbs)
        if cnt == 0:
            continue
        share = out[m] / cnt
        for k in range(cnt):
            out[nbs[k]] += share
        out[m] = 0.0


@kernel
def _diffuse(cells, kind, s, alpha, phi, tmp):
    """One explicit diffusion pass between fluid cells only (conservative)."""
    for n in range(cells.shape[0]):
        m = cells[n]
        acc = 0.0
        for a in range(3):
            if s[a] == 0:
                continue
            for sg in (-1, 1):
                nb = m + sg * s[a]
                if kind[nb] == 0:
                    acc += phi[nb] - phi[m]
        tmp[m] = phi[m] + alpha * acc
    for n in range(cells.shape[0]):
        phi[cells[n]] = tmp[cells[n]]


@kernel
def _particle_k(cell, active, vel, diam, drag_factor, law, eps_c, uc, rho, mu, vcell, kp, kc, sc):
    """K of every particle at its cell's air, and per cell sum K / V and sum K v / V."""
    for i in range(cell.shape[0]):
        c = cell[i]
        if c < 0 or not active[i]:
            continue
        rx = uc[c, 0] - vel[i, 0]
        ry = uc[c, 1] - vel[i, 1]
        rz = uc[c, 2] - vel[i, 2]
        rel = math.sqrt(rx * rx + ry * ry + rz * rz)
        kp[i] = drag_k(law, eps_c[c], diam[i], rel, rho, mu) * drag_factor[i]
        kc[c] += kp[i] / vcell
        for a in range(3):
            sc[c, a] += kp[i] * vel[i, a] / vcell


@kernel
def _forces(cell, kp, vel, uc, force):
    for i in range(cell.shape[0]):
        c = cell[i]
        for a in range(3):
            force[i, a] = kp[i] * (uc[c, a] - vel[i, a]) if c >= 0 else 0.0


@kernel
def _locate(pos, lo, h, shape, g, d1, d2, kind, fluid_only, cell):
    """Flat index of the cell holding each particle centre (Domain.cell_of), -1 outside
    the interior and, with ``fluid_only``, in a solid, inlet or outlet cell."""
    for i in range(pos.shape[0]):
        c = 0
        for b in range(3):
            k = int(math.floor((pos[i, b] - lo[b]) / h[b]))
            if k < 0 or k >= shape[b]:
                c = -1
                break
            c = c * (d1 if b == 1 else (d2 if b == 2 else 1)) + k + g[b]
        cell[i] = c if c >= 0 and (kind[c] == 0 or not fluid_only) else -1


@kernel
def _cell_velocity(q0, q1, q2, s, uc):
    """Air velocity at the cell centres, (cells, 3): the mean of the two faces of each
    axis (the face value itself along a one-cell periodic axis, stride 0). Cells of the
    first layer of an axis (ghosts, never a particle's cell) take their one face."""
    for m in range(q0.shape[0]):
        for a in range(3):
            q = q0 if a == 0 else (q1 if a == 1 else q2)
            sa = s[a]
            if sa == 0 or m < sa:
                uc[m, a] = q[m]
            else:
                uc[m, a] = 0.5 * (q[m] + q[m - sa])


@kernel
def _add_volume(cell, vol, active, out):
    """Each active particle's volume (m^3) to the cell of its centre (-1: none)."""
    for i in range(cell.shape[0]):
        if cell[i] >= 0 and active[i]:
            out[cell[i]] += vol[i]


@exact_kernel
def _reaction(cell, force, vcell, src):
    """Two-way: the air's source per unit volume in each cell, -sum f_i / V (N/m^3)."""
    for i in range(cell.shape[0]):
        c = cell[i]
        if c >= 0:
            for a in range(3):
                src[c, a] -= force[i, a] / vcell


@kernel
def _total_force(force, vol, active, rho, gravity, buoyancy, total):
    """What the DEM gets: the fluid force, minus rho V g (hydrostatic buoyancy) if asked,
    zero for inactive particles. The volumes come from numpy (its r**3 is a pow, Numba's
    two multiplications, 1 ulp apart at times)."""
    for i in range(force.shape[0]):
        for a in range(3):
            t = force[i, a]
            if buoyancy:
                t -= rho * vol[i] * gravity[a]
            total[i, a] = t if active[i] else 0.0


@exact_kernel
def _face_means(kc, sc, rho, eps, s, kdrag0, kdrag1, kdrag2, src0, src1, src2):
    """The implicit drag K / (rho eps) and its source S / (rho eps) of the cells, carried
    to the faces as the mean of their two cells (the cell's own value along a one-cell
    axis). Faces of the last layer of an axis (ghosts) take their one cell."""
    n = kc.shape[0]
    for m in range(n):
        for a in range(3):
            sa = s[a]
            kd = kdrag0 if a == 0 else (kdrag1 if a == 1 else kdrag2)
            sr = src0 if a == 0 else (src1 if a == 1 else src2)
            k0 = kc[m] / (rho * eps[m])
            s0 = sc[m, a] / (rho * eps[m])
            if sa == 0 or m + sa >= n:
                kd[m] = k0
                sr[m] = s0
            else:
                kd[m] = 0.5 * (k0 + kc[m + sa] / (rho * eps[m + sa]))
                sr[m] = 0.5 * (s0 + sc[m + sa, a] / (rho * eps[m + sa]))


def periodic_fold(arr: np.ndarray, periodic) -> None:
    """Add what was deposited in periodic ghost layers to the cells they image (in place)."""
    for b in range(3):
        if not periodic[b] or arr.shape[b] == 1:
            continue
        n = arr.shape[b] - 2 * G
        lo_g = [slice(None)] * 3
        lo_i = [slice(None)] * 3
        lo_g[b], lo_i[b] = slice(0, G), slice(n, n + G)
        hi_g = [slice(None)] * 3
        hi_i = [slice(None)] * 3
        hi_g[b], hi_i[b] = slice(n + G, n + 2 * G), slice(G, 2 * G)
        arr[tuple(lo_i)] += arr[tuple(lo_g)]
        arr[tuple(hi_i)] += arr[tuple(hi_g)]
        arr[tuple(lo_g)] = 0.0
        arr[tuple(hi_g)] = 0.0


@dataclass
class ExchangeLedger:
    """Impulse (N s) given to the particles and taken from the air, summed over a run."""

    to_particles: np.ndarray = field(default_factory=lambda: np.zeros(3))
    from_air: np.ndarray = field(default_factory=lambda: np.zeros(3))
    exchanges: int = 0

    def to_dict(self) -> dict:
        return {"to_particles": self.to_particles.tolist(), "from_air": self.from_air.tolist(),
                "exchanges": self.exchanges}


class Coupling:
    """Two-way (or one-way) coupling of a :class:`FlowSolver` and a DEM ``Simulation``.

    ``drag`` a name of DRAG, ``void_fraction`` of VOID_FRACTION, ``interval`` DEM steps per
    exchange and fluid step, ``smoothing`` the void-fraction smoothing length in particle
    diameters, ``eps_min`` the smallest void fraction the closures see, ``buoyancy``
    adds -rho_air V g to each particle (the hydrostatic part, taken out of the air's p).
    """

    def __init__(self, solver, sim, drag: str = "di_felice", mode: str = "two_way", interval: int = 20,
                 void_fraction: str = "smoothed", smoothing: float = 3.0, eps_min: float = 0.3,
                 pressure_gradient: bool = False, buoyancy: bool = True):
        if drag not in DRAG:
            raise SimcoreInputError(f"drag closure {drag!r} is unknown; known: {', '.join(DRAG)}")
        if void_fraction not in VOID_FRACTION:
            raise SimcoreInputError(f"void fraction model {void_fraction!r} is unknown; known: "
                                    f"{', '.join(VOID_FRACTION)}")
        if mode not in ("one_way", "two_way"):
            raise SimcoreInputError(f"coupling mode {mode!r} must be one_way or two_way")
        if int(interval) < 1:
            raise SimcoreInputError(f"coupling interval {interval!r} must be >= 1 DEM step")
        if not (0 < eps_min < 1):
            raise SimcoreInputError(f"eps_min {eps_min!r} must be in (0, 1)")
        self.solver, self.sim = solver, sim
        self.drag, self.law = drag, DRAG[drag]
        self.mode, self.interval = mode, int(interval)
        self.void_model, self.smoothing, self.eps_min = void_fraction, float(smoothing), float(eps_min)
        self.pressure_gradient, self.buoyancy = bool(pressure_gradient), bool(buoyancy)
        d = solver.domain
        self.vcell = float(np.prod([d.h[a] for a in range(3)]))
        self.ledger = ExchangeLedger()
        self.kind_flat = np.ascontiguousarray(d.kind.reshape(-1))
        self.g = np.array(d.g, dtype=np.int64)
        self.forces = np.zeros((0, 3))
        self.cell_source = np.zeros(d.dims + (3,))

    # ------------------------------------------------------------------ pieces
    def void_fraction(self) -> np.ndarray:
        """eps per cell (padded shape) from the active particles."""
        sv = self.solver
        d = sv.domain
        st = self.sim.state
        n = st.n
        pos, rad, act = st.pos[:n], st.radius[:n], st.active[:n]
        vol = np.zeros(int(np.prod(d.dims)))
        if self.void_model == "cell":
            c = self._locate(pos, fluid_only=False)
            _add_volume(c, 4.0 / 3.0 * math.pi * np.ascontiguousarray(rad) ** 3, np.ascontiguousarray(act), vol)
        else:
            _deposit_cic(np.ascontiguousarray(pos), np.ascontiguousarray(rad), np.ascontiguousarray(act),
                         d.lo, d.h, self.g, d.dims[0], d.dims[1], d.dims[2], vol)
        vol3 = vol.reshape(d.dims)
        periodic_fold(vol3, d.periodic)
        _fold_to_fluid(self.kind_flat, sv.s, vol)
        if self.void_model == "smoothed" and n > 0 and act.any():
            dmean = 2.0 * float(rad[act].mean())
            ell = self.smoothing * dmean
            active_axes = [a for a in range(3) if d.dims[a] > 1]
            hmin = float(min(d.h[a] for a in active_axes))
            alpha = 1.0 / (2 * len(active_axes) + 1)
            # each pass adds a variance 2 alpha h^2 per axis; the target is that of a
            # box of width ell: ell^2 / 12
            passes = int(math.ceil(ell * ell / 12.0 / (2.0 * alpha * hmin * hmin)))
            tmp = vol.copy()
            for _ in range(min(passes, 400)):
                periodic_copy(vol3, d.periodic)
                _diffuse(sv.cells, self.kind_flat, sv.s, alpha, vol, tmp)
        periodic_copy(vol3, d.periodic)
        eps = 1.0 - vol / self.vcell
        eps = np.maximum(eps, self.eps_min).reshape(d.dims)
        return eps

    def exchange(self, dt: float, fluid_step=None) -> None:
        """Forces on the particles for the next ``dt`` s; ``fluid_step()`` advances the air
        by dt in between (two-way: with the particles' drag implicit in it)."""
        sv, st = self.solver, self.sim.state
        d = sv.domain
        n = st.n
        eps = self.void_fraction()
        if self.mode == "two_way":
            sv.set_void_fraction(eps)
        vel = np.ascontiguousarray(st.vel[:n])
        rad = np.ascontiguousarray(st.radius[:n])
        act = np.ascontiguousarray(st.active[:n])
        size = self.kind_flat.size
        uc = np.empty((size, 3))
        _cell_velocity(sv.q[0].reshape(-1), sv.q[1].reshape(-1), sv.q[2].reshape(-1), sv.s, uc)
        cell = self._locate(st.pos[:n], fluid_only=True)
        kc = np.zeros(size)
        sc = np.zeros((size, 3))
        kp = np.zeros(n)
        _particle_k(cell, act, vel, 2.0 * rad, np.ascontiguousarray(st.drag_factor[:n]), self.law,
                    eps.reshape(-1), uc, d.rho, d.mu, self.vcell, kp, kc, sc)
        if self.mode == "two_way" and fluid_step is not None:
            # the air's step with the drag implicit (faces: mean of their two cells), then
            # the particles feel the air it produced: steady states independent of dt
            periodic_copy(kc.reshape(d.dims), d.periodic)
            periodic_copy(sc.reshape(d.dims + (3,)), d.periodic)
            _face_means(kc, sc, d.rho, eps.reshape(-1), sv.s, *(x.reshape(-1) for x in sv.kdrag),
                        *(x.reshape(-1) for x in sv.src))
            sv.update_damping()
            fluid_step()
            _cell_velocity(sv.q[0].reshape(-1), sv.q[1].reshape(-1), sv.q[2].reshape(-1), sv.s, uc)
        elif fluid_step is not None:
            fluid_step()
        force = np.zeros((n, 3))
        _forces(cell, kp, vel, uc, force)
        if self.pressure_gradient:
            grad = self._grad_p()
            ok = cell >= 0
            vol = 4.0 / 3.0 * math.pi * st.radius[:n] ** 3
            force[ok] -= vol[ok, None] * grad[cell[ok]]
        if self.mode == "two_way":
            src = np.zeros((size, 3))
            _reaction(cell, force, self.vcell, src)
            self.cell_source = src.reshape(d.dims + (3,))
            self.ledger.from_air -= src.sum(axis=0) * self.vcell * dt
        self.ledger.to_particles += force.sum(axis=0) * dt
        self.ledger.exchanges += 1
        total = np.empty((n, 3))
        _total_force(force, 4.0 / 3.0 * math.pi * rad ** 3, act, d.rho, np.asarray(self.sim.gravity, dtype=float),
                     self.buoyancy, total)
        self.forces = force
        self.sim.external_force = total

    def _locate(self, pos, fluid_only: bool) -> np.ndarray:
        d = self.solver.domain
        cell = np.empty(pos.shape[0], dtype=np.int64)
        _locate(np.ascontiguousarray(pos, dtype=float), d.lo, d.h, np.array(d.shape, dtype=np.int64), self.g,
                d.dims[1], d.dims[2], self.kind_flat, fluid_only, cell)
        return cell

    def _grad_p(self) -> np.ndarray:
        sv = self.solver
        d = sv.domain
        p = sv.p * d.rho
        out = np.zeros(d.dims + (3,))
        for a in range(3):
            if d.dims[a] > 1:
                out[..., a] = (np.roll(p, -1, axis=a) - np.roll(p, 1, axis=a)) / (2 * d.h[a])
        return out.reshape(-1, 3)

    # ------------------------------------------------------------------ run
    def run(self, duration: float, fluid: bool = True) -> None:
        """Advance DEM and air together by ``duration`` s (``fluid=False`` freezes the air:
        a steady field, particles only feel it)."""
        sim = self.sim
        sim._set_time_step()
        dt_f = self.interval * sim.dt
        n = max(1, int(round(duration / dt_f)))
        for _ in range(n):
            self.exchange(dt_f, self._fluid_stepper(dt_f) if fluid else None)
            sim.step(self.interval)

    def _fluid_stepper(self, dt_f: float):
        sv = self.solver

        def step():
            sub = max(1, int(math.ceil(dt_f / sv.stable_dt(0.5))))
            for _k in range(sub):
                sv._step(dt_f / sub)
            sv._blow_up_check("coupled solve")
        return step
