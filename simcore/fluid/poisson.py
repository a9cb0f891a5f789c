"""The pressure Poisson equation lap(p) = rhs on the fluid cells, assembled once per domain.

Links between two fluid cells across an unknown face carry 1/h^2; a link to an outlet
cell is a Dirichlet p = 0 there (or the value an opening sets there:
:meth:`Poisson.dirichlet_rhs`); a fixed face (wall, inlet) carries no link (the Neumann
condition of the projection). A domain without outlet is singular: the level of p is then
fixed in the first cell (its row and column replaced by the identity, which
keeps the matrix symmetric). Solved by a sparse LU (SuperLU, scipy) up to ``LU_MAX``
unknowns and by algebraic multigrid (pyamg, smoothed aggregation as a preconditioner of
conjugate gradients) above, where LU fill-in grows too fast in 3-D.

The LU takes the minimum-degree ordering of A^T + A (the matrix is symmetric): on the
5- and 7-point Laplacians it has about half the fill of SuperLU's default COLAMD and its
triangular solves are 2-3x faster (measured in docs/simcore_fluid.md, Speed). The AMG
solve runs with OpenBLAS held to one thread: pyamg's CG calls BLAS dot products on
vectors of some 10^4 entries, where OpenBLAS's threads only add their wake-up cost (on
the shared, loaded machine a 16 000-entry dot product took 35 ms instead of 3 us).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from simcore.errors import SimcoreInputError
from simcore.fluid.boundary import periodic_copy
from simcore.fluid.grid import FLUID, OUTLET

LU_MAX = {2: 400_000, 3: 60_000}
_CONTROLLER = None


def _one_blas_thread():
    """A context holding BLAS to one thread (threadpoolctl's controller, made once: a
    fresh ``threadpool_limits`` scans the loaded libraries each time, 5 ms)."""
    global _CONTROLLER
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


class Poisson:
    def __init__(self, domain, unknown: list[np.ndarray], tol: float = 1e-10):
        kind = domain.kind
        dims = kind.shape
        inner = np.zeros(dims, dtype=bool)
        inner[domain.inner] = True
        fluid = (kind == FLUID) & inner
        self.cells = np.flatnonzero(fluid.reshape(-1)).astype(np.int64)
        n = self.cells.size
        pidx = np.full(dims, -1, dtype=np.int64)
        pidx.reshape(-1)[self.cells] = np.arange(n)
        periodic_copy(pidx, domain.periodic)
        flat_p = pidx.reshape(-1)
        kflat = kind.reshape(-1)
        strides = np.array(kind.strides) // kind.itemsize
        strides[np.array(dims) == 1] = 0
        # every open face of every fluid cell: (row, column or -1 for p = 0, face, axis, 1/h^2)
        rows, cols, faces, axes, ws, nbs, signs = [], [], [], [], [], [], []
        dirichlet = False
        for a in range(3):
            w = 1.0 / domain.h[a] ** 2
            unk = unknown[a].reshape(-1)
            s = int(strides[a])
            for sign in (1, -1):
                face = self.cells if sign == 1 else self.cells - s
                nb = self.cells + sign * s
                open_ = unk[face]
                to_out = open_ & (kflat[nb] == OUTLET)
                dirichlet |= bool(to_out.any())
                r = np.flatnonzero(open_)
                rows.append(r)
                cols.append(np.where(to_out[r], -1, flat_p[nb[r]]))
                faces.append(face[r])
                axes.append(np.full(r.size, a))
                ws.append(np.full(r.size, w))
                nbs.append(nb[r])
                signs.append(np.full(r.size, sign))
        self.l_row = np.concatenate(rows)
        self.l_col = np.concatenate(cols)
        self.l_face = np.concatenate(faces)
        self.l_axis = np.concatenate(axes)
        self.l_w = np.concatenate(ws)
        # the Dirichlet links (to an outlet cell): the row, the outlet cell, and on which
        # side of the row's cell it lies (+1: the + side); its weight at each update
        dl = np.flatnonzero(self.l_col < 0)
        self.d_link = dl
        self.d_row = self.l_row[dl]
        self.d_cell = np.concatenate(nbs)[dl]
        self.d_sign = np.concatenate(signs)[dl]
        self.d_w = self.l_w[dl]
        counts = np.bincount(self.l_row, minlength=n)
        if np.any(counts == 0):
            bad = int(np.flatnonzero(counts == 0)[0])
            ijk = np.array(np.unravel_index(self.cells[bad], dims)) - np.array(domain.g)
            raise SimcoreInputError(
                f"fluid cell {tuple(int(x) for x in ijk)} is closed on every side: no air can move there "
                f"(a slot narrower than two cells?); refine the grid or open it")
        self.singular = not dirichlet
        self.n = n
        self.tol = tol
        self.ndim = domain.ndim
        self.method = "lu" if n <= LU_MAX[self.ndim] else "amg"
        self._x0 = np.zeros(n)
        self.factorisations = 0
        self.update(None)

    def _pattern(self) -> None:
        """The matrix's sparsity once: every entry (links off the diagonal, then the
        diagonal) goes to one slot of a CSC data array, duplicates summed, in the order
        of the entries (what coo -> csr -> sum_duplicates did). A singular box drops
        row and column 0 and keeps the (0, 0) slot for its 1."""
        n = self.n
        off = self.l_col >= 0
        rows = np.concatenate([self.l_row[off], np.arange(n)])
        cols = np.concatenate([self.l_col[off], np.arange(n)])
        keep = np.ones(rows.size, dtype=bool)
        if self.singular:
            keep = ((rows != 0) & (cols != 0)) | ((rows == 0) & (cols == 0))
        key = cols[keep] * n + rows[keep]          # CSC order: by column, then row
        uniq, inv = np.unique(key, return_inverse=True)
        self._off, self._keep, self._inv, self._nnz = off, keep, inv, uniq.size
        self._indices = (uniq % n).astype(np.int32)
        self._indptr = np.searchsorted(uniq // n, np.arange(n + 1)).astype(np.int32)

    def update(self, coef) -> None:
        """(Re)assemble and factorise with face coefficients ``coef`` (a list of three
        padded arrays, or None for 1): lap becomes div(coef grad)."""
        n = self.n
        if not hasattr(self, "_inv"):
            self._pattern()
        c = np.ones(self.l_w.size)
        if coef is not None:
            for a in range(3):
                sel = self.l_axis == a
                c[sel] = coef[a].reshape(-1)[self.l_face[sel]]
        v = self.l_w * c
        self.d_w = v[self.d_link]
        diag = -np.bincount(self.l_row, weights=v, minlength=n)
        vals = np.concatenate([v[self._off], diag])
        if self.singular:
            # p[0] = 0: row and column 0 are the identity (b[0] = 0 in solve, so dropping
            # column 0 from the other rows changes nothing; A stays symmetric)
            vals[self._off.sum()] = 1.0
        data = np.bincount(self._inv, weights=vals[self._keep], minlength=self._nnz)
        A = sp.csc_matrix((data, self._indices, self._indptr), shape=(n, n))
        self.A = A
        self.factorisations += 1
        if self.method == "lu":
            self._lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A")
        else:
            import pyamg

            with _one_blas_thread():
                self._amg = pyamg.smoothed_aggregation_solver(-A.tocsr(), symmetry="symmetric")

    def dirichlet_rhs(self, p_flat: np.ndarray) -> np.ndarray:
        """What the outlet cells' pressures ``p_flat`` (padded, flattened) add to the
        right-hand side: a row's link to an outlet at p_b moves w p_b there (an outlet
        at p = 0 adds nothing)."""
        return np.bincount(self.d_row, weights=self.d_w * p_flat[self.d_cell], minlength=self.n)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        b = np.array(rhs, dtype=float)
        if self.singular:
            b[0] = 0.0
        if self.method == "lu":
            return self._lu.solve(b)
        with _one_blas_thread():
            x = self._amg.solve(-b, x0=self._x0, tol=self.tol, accel="cg", maxiter=200)
        self._x0 = x
        return x
