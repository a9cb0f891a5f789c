"""Turbulence closures, registered by name: the standard k-epsilon model (RANS).

Launder and Spalding (1974, Comput. Methods Appl. Mech. Eng. 3:269), constants
C_mu = 0.09, C_1 = 1.44, C_2 = 1.92, sigma_k = 1.0, sigma_eps = 1.3::

    Dk/Dt   = div((nu + nu_t/sigma_k) grad k) + P - eps
    Deps/Dt = div((nu + nu_t/sigma_eps) grad eps) + eps/k (C_1 P - C_2 eps)
    nu_t = C_mu k^2 / eps,  P = nu_t 2 S_ij S_ij

on the cell centres, first-order upwind advection (bounded: k and eps stay positive),
destruction terms implicit. Inlets carry k = 3/2 (I U)^2 and eps = C_mu^(3/4)
k^(3/2) / l with I the turbulence intensity and l = 0.07 of the inlet's smallest
width; outlets have zero normal gradient of k and eps. Walls: standard log-law wall
functions (simcore.fluid.wall, OpenFOAM's kqRWallFunction, epsilonWallFunction and
nutkWallFunction): zero gradient of k, the log layer's eps and production of k in the
cells next to a wall, and the wall shear of the log law on the tangential velocity
(``wall="log_law"``, the default; ``wall="low_re"`` keeps nu_t = 0 on the wall faces).
Only the div(nu_t grad u) part of the eddy stress is applied (the transpose part is
zero for a uniform nu_t and small in a jet).
"""

from __future__ import annotations

import numba
import numpy as np

from simcore._numba import kernel, prange, twins
from simcore.errors import SimcoreInputError
from simcore.fluid.grid import FLUID, INLET, WALL, periodic_copy
from simcore.fluid.kernels import _twins_exact_division
from simcore.fluid.wall import (
    E_WALL,
    KAPPA_WALL,
    WALL_TREATMENTS,
    Y_PLUS_LAM,
    WallFaces,
    wall_functions,
    wall_ghost_viscosity,
)

C_MU, C_1, C_2, SIGMA_K, SIGMA_E, KAPPA = 0.09, 1.44, 1.92, 1.0, 1.3, 0.41


def _transport(cells, phi, uc, vc, wc, nu_d, src, sink, h, s, dt, out):
    """One explicit upwind step of a cell scalar, with an implicit sink (1/s); ``dt`` per
    cell (the local steps of simcore.fluid.steady; a transient step passes one value)."""
    for n in prange(cells.shape[0]):
        m = cells[n]
        p0 = phi[m]
        acc = src[n]
        for a in range(3):
            sa = s[a]
            ha = h[a]
            if a == 0:
                q = uc
            elif a == 1:
                q = vc
            else:
                q = wc
            fp = q[m]          # +face velocity
            fm = q[m - sa]     # -face velocity
            # upwind fluxes through the two faces (non-conservative form u grad phi)
            up = p0 if fp > 0.0 else phi[m + sa]
            um = phi[m - sa] if fm > 0.0 else p0
            acc -= (fp * up - fm * um - p0 * (fp - fm)) / ha
            dp = 0.5 * (nu_d[m] + nu_d[m + sa])
            dm = 0.5 * (nu_d[m] + nu_d[m - sa])
            acc += (dp * (phi[m + sa] - p0) - dm * (p0 - phi[m - sa])) / (ha * ha)
        v = (p0 + dt[n] * acc) / (1.0 + dt[n] * sink[n])
        out[m] = v if v > 1e-14 else 1e-14


@numba.njit(inline="always")
def _grad(q, m, sa, sb, h, b, diag):
    """d q / d x_b at the centre of cell m (q on the +a faces): the one-sided difference
    across the cell for b = a, the central difference of the face-pair means otherwise;
    0 along an axis of one periodic cell (stride 0)."""
    if sb == 0:
        return 0.0
    # h[b] read here, not hoisted out of the cell loop: a loop-invariant divisor becomes a
    # multiplication by its reciprocal under fastmath's arcp (see kernels.py)
    if diag:
        return (q[m] - q[m - sa]) / h[b]
    cp = 0.5 * (q[m + sb] + q[m + sb - sa])
    cm = 0.5 * (q[m - sb] + q[m - sb - sa])
    return (cp - cm) / (2.0 * h[b])


def _strain2(cells, u, v, w, h, s, out):
    """2 S_ij S_ij at the cell centres (1/s^2), from the face velocities (the gradient in
    nine scalars: a per-cell 3 x 3 array was a heap allocation per cell)."""
    s0, s1, s2 = s[0], s[1], s[2]
    for n in prange(cells.shape[0]):
        m = cells[n]
        g00 = _grad(u, m, s0, s0, h, 0, True)
        g01 = _grad(u, m, s0, s1, h, 1, False)
        g02 = _grad(u, m, s0, s2, h, 2, False)
        g10 = _grad(v, m, s1, s0, h, 0, False)
        g11 = _grad(v, m, s1, s1, h, 1, True)
        g12 = _grad(v, m, s1, s2, h, 2, False)
        g20 = _grad(w, m, s2, s0, h, 0, False)
        g21 = _grad(w, m, s2, s1, h, 1, False)
        g22 = _grad(w, m, s2, s2, h, 2, True)
        acc = 0.0
        # the nine terms in the order of the double loop over (a, b) they replace
        for x, y in ((g00, g00), (g01, g10), (g02, g20), (g10, g01), (g11, g11), (g12, g21),
                     (g20, g02), (g21, g12), (g22, g22)):
            sab = 0.5 * (x + y)
            acc += 2.0 * sab * sab
        out[n] = acc


# serial and parallel (simcore._numba.twins): per-cell writes, bitwise alike
_transport_serial, _transport_parallel = twins(_transport)
# without fastmath's arcp (as kernels.divergence): the parallel loop hoists h[b] and would
# multiply by 1/h where the serial loop divides
_strain2_serial, _strain2_parallel = _twins_exact_division(_strain2)


@kernel
def _zero_gradient(g_unique, g_start, g_nb, inlet, inlet_val, f):
    """Ghost cells: the mean of their fluid neighbours; inlet cells: the inlet value."""
    for n in range(g_unique.shape[0]):
        acc = 0.0
        for e in range(g_start[n], g_start[n + 1]):
            acc += f[g_nb[e]]
        f[g_unique[n]] = acc / (g_start[n + 1] - g_start[n])
    for n in range(inlet.shape[0]):
        v = inlet_val[n]
        f[inlet[n]] = v if v > 1e-14 else 1e-14


class KEpsilon:
    """Standard k-epsilon; ``intensity`` of the inlets (default 5 %); ``wall`` the wall
    treatment (simcore.fluid.wall.WALL_TREATMENTS: "log_law" or "low_re")."""

    name = "k_epsilon"

    def __init__(self, solver, intensity: float = 0.05, wall: str = "log_law"):
        if not (0 < intensity < 1):
            raise SimcoreInputError(f"turbulence intensity {intensity!r} must be in (0, 1)")
        if wall not in WALL_TREATMENTS:
            raise SimcoreInputError(f"wall treatment {wall!r} is unknown; known: {', '.join(WALL_TREATMENTS)}")
        self.wall = wall
        d = solver.domain
        self.intensity = float(intensity)
        kind = d.kind
        speed = np.linalg.norm(d.cell_vel, axis=-1)
        u_ref = solver.u_ref
        self.k = np.full(kind.shape, 1.5 * (self.intensity * u_ref) ** 2 * 1e-2)
        l_in = 0.07 * self._inlet_width(d)
        self.k_in = 1.5 * (self.intensity * speed) ** 2
        self.e_in = C_MU ** 0.75 * np.maximum(self.k_in, 1e-14) ** 1.5 / l_in
        self.eps = np.full(kind.shape, C_MU ** 0.75 * self.k.max() ** 1.5 / l_in)
        # the room's air entering an opening (Domain.opening) brings these start values
        self.k_amb, self.e_amb = float(self.k.max()), float(self.eps.max())
        self.cells = solver.cells
        # ghost cells next to fluid: zero gradient (mean of their fluid neighbours)
        flat = kind.reshape(-1)
        st = solver.s
        ghosts, nbs = [], []
        for a in range(3):
            if d.periodic[a] and d.shape[a] == 1:
                continue
            for sg in (1, -1):
                nb = self.cells + sg * st[a]
                sel = flat[nb] != FLUID
                ghosts.append(nb[sel])
                nbs.append(self.cells[sel])
        self.g_cell = np.concatenate(ghosts) if ghosts else np.zeros(0, np.int64)
        self.g_nb = np.concatenate(nbs) if nbs else np.zeros(0, np.int64)
        active = [not (d.periodic[a] and d.shape[a] == 1) for a in range(3)]
        self.walls = WallFaces(flat, self.cells, st, d.h, active, WALL)
        self.inlet = np.flatnonzero(flat == INLET)
        self.nu_t = np.zeros(kind.shape)
        self.max_ratio = 1e5
        self._periodic = d.periodic
        order = np.argsort(self.g_cell, kind="stable")
        gc = self.g_cell[order]
        self.g_sorted_nb = self.g_nb[order]
        self.g_unique, first = np.unique(gc, return_index=True)
        self.g_start = np.append(first, gc.size).astype(np.int64)
        self.k_in_flat = self.k_in.reshape(-1)[self.inlet].copy()
        self.e_in_flat = self.e_in.reshape(-1)[self.inlet].copy()
        self._fill()

    @staticmethod
    def _inlet_width(d) -> float:
        ins = d.kind == INLET
        if not ins.any():
            return float(np.max(d.hi - d.lo))
        widths = []
        for a in range(3):
            if d.periodic[a] and d.shape[a] == 1:
                continue
            cols = np.any(ins, axis=tuple(b for b in range(3) if b != a))
            n = int(cols[d.inner[a]].sum())
            if n > 0:
                widths.append(n * d.h[a])
        return float(min(widths)) if widths else float(np.max(d.hi - d.lo))

    def _fill(self):
        _zero_gradient(self.g_unique, self.g_start, self.g_sorted_nb, self.inlet, self.k_in_flat, self.k.reshape(-1))
        _zero_gradient(self.g_unique, self.g_start, self.g_sorted_nb, self.inlet, self.e_in_flat,
                       self.eps.reshape(-1))
        periodic_copy(self.k, self._periodic)
        periodic_copy(self.eps, self._periodic)

    def update(self, solver, dt) -> None:
        """One step of k and eps; ``dt`` (s) one value or one per fluid cell."""
        self._periodic = solver.domain.periodic
        h, s = solver.h, solver.s
        c = self.cells
        par = solver.parallel
        strain2 = _strain2_parallel if par else _strain2_serial
        transport = _transport_parallel if par else _transport_serial
        qf = [q.reshape(-1) for q in solver.q]
        s2 = np.empty(c.size)
        strain2(c, qf[0], qf[1], qf[2], h, s, s2)
        k = self.k.reshape(-1)
        e = self.eps.reshape(-1)
        nut = (C_MU * k * k / e)
        nut = np.minimum(nut, self.max_ratio * solver.nu0)
        prod = nut[c] * s2
        # limit production at stagnation points (Menter's limiter, 10 eps)
        prod = np.minimum(prod, 10.0 * e[c])
        nu0 = solver.nu0
        wf = self.walls
        if wf.size:
            # the wall cells' production from the wall shear (epsilonWallFunction's G)
            wall_functions(wf.cell, wf.y, wf.weight, wf.slot, k, qf[0], qf[1], qf[2], s[0], s[1], s[2],
                           solver.domain.cell_vel.reshape(-1, 3)[wf.ghost], nu0, self.wall == "log_law", C_MU,
                           KAPPA_WALL, E_WALL, Y_PLUS_LAM, wf.nut_w, wf.g_cell)
            prod[wf.cell_pos] = wf.g_cell
        kn = k.copy()
        en = e.copy()
        dt = np.full(c.size, dt) if np.ndim(dt) == 0 else np.asarray(dt, dtype=float)
        transport(c, k, qf[0], qf[1], qf[2], nu0 + nut / SIGMA_K, prod, e[c] / k[c], h, s, dt, kn)
        transport(c, e, qf[0], qf[1], qf[2], nu0 + nut / SIGMA_E, C_1 * prod * e[c] / k[c],
                   C_2 * e[c] / k[c], h, s, dt, en)
        if wf.size:
            wc = wf.wall_cells
            en[wc] = C_MU ** 0.75 / KAPPA_WALL * kn[wc] ** 1.5 * wf.eps_coef
        k[:] = kn
        e[:] = en
        self._fill()
        op = solver.openings
        if op is not None and op.inflow.any():
            # inflow through an opening: the ambient values (outflow: zero gradient)
            k[op.cells[op.inflow]] = self.k_amb
            e[op.cells[op.inflow]] = self.e_amb
        nut = np.minimum(C_MU * k * k / e, self.max_ratio * nu0)
        nut[solver.domain.kind.reshape(-1) != FLUID] = 0.0
        self.nu_t.reshape(-1)[:] = nut
        solver.nu[...] = nu0 + self.nu_t
        if wf.size:
            # the wall faces' viscosity nu0 + nu_t,w from the new k (nutkWallFunction)
            wall_functions(wf.cell, wf.y, wf.weight, wf.slot, k, qf[0], qf[1], qf[2], s[0], s[1], s[2],
                           solver.domain.cell_vel.reshape(-1, 3)[wf.ghost], nu0, self.wall == "log_law", C_MU,
                           KAPPA_WALL, E_WALL, Y_PLUS_LAM, wf.nut_w, wf.g_cell)
            wall_ghost_viscosity(wf.g_unique, wf.g_start, wf.g_face, wf.cell, wf.nut_w, nu0, solver.nu.reshape(-1))
            periodic_copy(solver.nu, self._periodic)


MODELS = {"k_epsilon": KEpsilon}


def make(spec, solver):
    """A turbulence model by name (or a dict {"model": name, ...options})."""
    opts = {}
    if isinstance(spec, dict):
        opts = {k: v for k, v in spec.items() if k != "model"}
        spec = spec.get("model")
    if spec not in MODELS:
        raise SimcoreInputError(f"turbulence model {spec!r} is unknown; known: laminar, {', '.join(MODELS)}")
    m = MODELS[spec](solver, **opts)
    m._periodic = solver.domain.periodic
    return m
