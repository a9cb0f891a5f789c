"""Which faces are unknowns, and the rules that give every other face its value.

Per velocity component: a face is an *unknown* when both its cells are fluid, or one is
fluid and the other an outlet. A face between a fluid cell and a wall or inlet cell is
*fixed* at that cell's normal velocity. Every remaining face inside the arrays is a
*ghost slot*, read only by the stencils of its unknown neighbours: across a wall or an
inlet it holds the reflection 2 u_wall - u (no slip at the cell face), beyond an
outlet the neighbour's value (zero normal gradient). Periodic axes copy their ghost
layers from the opposite side instead.
"""

from __future__ import annotations

import numpy as np

from simcore._numba import kernel
from simcore.fluid.grid import FLUID, OUTLET, G, periodic_copy  # noqa: F401  (re-exported)


def unknown_faces(domain, a: int) -> np.ndarray:
    """Boolean mask (padded shape) of the unknown faces of component ``a``."""
    kind, shape, periodic = domain.kind, domain.shape, domain.periodic
    dims = kind.shape
    k0 = kind
    k1 = np.roll(kind, -1, axis=a) if dims[a] > 1 else kind
    fl0, fl1 = k0 == FLUID, k1 == FLUID
    m = (fl0 & (fl1 | (k1 == OUTLET))) | ((k0 == OUTLET) & fl1)
    own = np.zeros(dims, dtype=bool)
    sl = []
    for b in range(3):
        n = shape[b]
        if b == a:
            sl.append(slice(G, n + G) if periodic[b] else slice(G - 1, n + G))
        else:
            sl.append(domain.inner[b])
    own[tuple(sl)] = True
    if a == 2 and shape[2] == 1:
        own[:] = False  # a plane flow has no w
    return m & own


@kernel
def _rules(kind, vel_a, unk, a, d0, d1, d2, per0, per1, per2, G_):
    s2 = 1
    s1 = d2
    s0 = d1 * d2
    strides = (s0, s1, s2)
    dims = (d0, d1, d2)
    per = (per0, per1, per2)
    ntot = d0 * d1 * d2
    fixed_slot = np.empty(ntot, np.int64)
    fixed_val = np.empty(ntot)
    nf = 0
    g_slot = np.empty(ntot, np.int64)
    g_start = np.zeros(ntot + 1, np.int64)
    g_nb = np.empty(6 * ntot, np.int64)
    g_coef = np.empty(6 * ntot)
    g_const = np.empty(6 * ntot)
    ng = 0
    ne = 0
    sa = strides[a]
    for i in range(d0):
        for j in range(d1):
            for k in range(d2):
                m = (i * d1 + j) * d2 + k
                if unk[m]:
                    continue
                idx = (i, j, k)
                skip = False
                for b in range(3):
                    if per[b] and dims[b] > 1:
                        n = dims[b] - 2 * G_
                        if idx[b] < G_ or idx[b] >= n + G_:
                            skip = True
                if skip:
                    continue
                if idx[a] == dims[a] - 1:
                    continue
                c0 = kind[m]
                c1 = kind[m + sa]
                if (c0 == 0 and c1 != 0 and c1 != 3) or (c1 == 0 and c0 != 0 and c0 != 3):
                    wall = m + sa if c0 == 0 else m
                    fixed_slot[nf] = m
                    fixed_val[nf] = vel_a[wall]
                    nf += 1
                    continue
                # ghost slot: the wall velocity is that of a wall/inlet cell beside it
                wall = -1
                if c0 != 0 and c0 != 3:
                    wall = m
                elif c1 != 0 and c1 != 3:
                    wall = m + sa
                first = ne
                for b in range(3):
                    sb = strides[b]
                    for sg in (-1, 1):
                        ib = idx[b] + sg
                        if ib < 0 or ib >= dims[b]:
                            continue
                        nb = m + sg * sb
                        if not unk[nb]:
                            continue
                        g_nb[ne] = nb
                        if b == a or wall < 0:
                            g_coef[ne] = 1.0
                            g_const[ne] = 0.0
                        else:
                            g_coef[ne] = -1.0
                            g_const[ne] = 2.0 * vel_a[wall]
                        ne += 1
                if ne > first:
                    g_slot[ng] = m
                    ng += 1
                    g_start[ng] = ne
    return (fixed_slot[:nf].copy(), fixed_val[:nf].copy(), g_slot[:ng].copy(), g_start[:ng + 1].copy(),
            g_nb[:ne].copy(), g_coef[:ne].copy(), g_const[:ne].copy())


def ghost_rules(domain, unk_mask: np.ndarray, a: int):
    """(fixed_slot, fixed_val, g_slot, g_start, g_nb, g_coef, g_const) of component ``a``."""
    d = domain.dims
    if d[a] == 1:
        e = np.zeros(0, np.int64)
        return e, np.zeros(0), e, np.zeros(1, np.int64), e, np.zeros(0), np.zeros(0)
    kind = np.ascontiguousarray(domain.kind.reshape(-1))
    vel = np.ascontiguousarray(domain.cell_vel[..., a].reshape(-1))
    per = [bool(p) for p in domain.periodic]
    return _rules(kind, vel, unk_mask.reshape(-1), a, d[0], d[1], d[2], per[0], per[1], per[2], G)


class Openings:
    """The pressure of a domain's openings (Domain.opening), moved with the flow.

    Each opening cell is an outlet cell of the pressure equation (a Dirichlet value held
    in the solver's ``p`` there); before each step its value becomes the total-pressure
    condition p0 = 0 read from the current normal speed u_n of its face (positive into
    the domain): p = -u_n^2 / 2 where air enters, p = 0 where it leaves, under-relaxed by
    ``relax``. The lag is one step; where the step's Courant number C is below 1 it is
    stable (a change of u_n moves p by u_n du_n, which moves u_n back by C du_n)."""

    def __init__(self, solver, relax: float = 1.0):
        d = solver.domain
        P = solver.poisson
        is_open = d.open_mask.reshape(-1)[P.d_cell]
        self.link = np.flatnonzero(is_open)
        self.cell = P.d_cell[self.link]
        # the face between the row's cell and the opening cell: its + face when the
        # opening lies on the + side, else the opening cell's own + face
        axes = P.l_axis[P.d_link[self.link]]
        sign = P.d_sign[self.link]
        row_cells = P.cells[P.d_row[self.link]]
        self.face = np.where(sign > 0, row_cells, self.cell)
        self.face_axis = axes
        self.inward = -sign.astype(float)      # u_n = inward * q[face]
        self.cells, self.inv = np.unique(self.cell, return_inverse=True)
        self.count = np.bincount(self.inv, minlength=self.cells.size).astype(float)
        self.relax = float(relax)
        self.inflow = np.zeros(self.cells.size, dtype=bool)

    def update(self, solver) -> None:
        """New opening pressures (kinematic, in ``solver.p``) from the current faces."""
        un = np.empty(self.face.size)
        for a in range(3):
            sel = self.face_axis == a
            if sel.any():
                un[sel] = self.inward[sel] * solver.q[a].reshape(-1)[self.face[sel]]
        inn = np.maximum(un, 0.0)
        target = -0.5 * np.bincount(self.inv, weights=inn * inn, minlength=self.cells.size) / self.count
        self.inflow = np.bincount(self.inv, weights=un, minlength=self.cells.size) > 0.0
        pf = solver.p.reshape(-1)
        pf[self.cells] += self.relax * (target - pf[self.cells])
