"""Model matrices and least squares that the fit, the ANOVA and the fit summary share.

A design matrix ``X`` (n x p) and the response are compressed once into the triangular
factor ``R`` of the QR decomposition of ``[X y]`` ((p+1) x (p+1)). Because
``R'R = [X y]'[X y]``, the residual sum of squares of ``y`` on any subset of the
columns of ``X`` equals that of the last column of ``R`` on the same columns of ``R``:
every extra, partial and sequential sum of squares then costs a (p+1)-row problem,
however many runs there are, with the accuracy of a QR solve (no normal equations).

Rank decisions are made on unit-length columns, so they do not depend on the units
a factor is coded in (``--factor x=-1:1`` with x up to 3e6 is as well posed as the
coded fit); a column counts as a combination of the columns before it when its part
orthogonal to them is below ``ALIAS_TOL`` of its length.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np

from doe.errors import UserError
from doe.terms import Term, model_matrix, term_name

ALIAS_TOL = 1e-9


def qr_r(a: np.ndarray) -> np.ndarray:
    """The triangular factor of a's QR (numpy's stubs type ``mode="r"`` as the (Q, R) pair)."""
    return cast(np.ndarray, np.linalg.qr(a, mode="r"))


def _factor_columns(f, x: np.ndarray, power: int) -> tuple[list[np.ndarray], list[str]]:
    """Columns of one factor inside a term: ``x^power``, or effect-coded levels."""
    if not f.categorical:
        return [x ** power], [f.name if power == 1 else f"{f.name}^{power}"]
    if power != 1:
        raise UserError(f"categorical factor {f.name} cannot be raised to power {power}")
    idx = np.rint(x).astype(int)
    cols, names = [], []
    last = len(f.levels) - 1
    for i, level in enumerate(f.levels[:-1]):
        # sum-to-zero (effect) coding, as Design-Expert codes categorical factors
        cols.append(np.where(idx == i, 1.0, np.where(idx == last, -1.0, 0.0)))
        names.append(f"{f.name}[{level}]")
    return cols, names


def term_columns(coded: np.ndarray, terms: Sequence[Term], factors):
    """Model matrix without intercept, with the column slice and column names per term."""
    x = np.atleast_2d(np.asarray(coded, dtype=float))
    if not any(f.categorical for f in factors):
        X = model_matrix(x, terms, intercept=False)
        names = [term_name(t, [f.name for f in factors]) for t in terms]
        return X, [slice(i, i + 1) for i in range(len(terms))], names
    cols: list[np.ndarray] = []
    slices, names = [], []
    for t in terms:
        group, gnames = [np.ones(x.shape[0])], [""]
        for j, p in enumerate(t):
            if p:
                fc, fn = _factor_columns(factors[j], x[:, j], p)
                group = [g * c for g in group for c in fc]
                gnames = [f"{a}:{b}" if a else b for a in gnames for b in fn]
        slices.append(slice(len(cols), len(cols) + len(group)))
        cols += group
        names += gnames
    X = np.column_stack(cols) if cols else np.empty((x.shape[0], 0))
    return X, slices, names


def effect_columns(labels: Sequence) -> tuple[np.ndarray, list]:
    """Sum-to-zero columns for a nuisance factor (blocks), levels in first-seen order."""
    labels = list(labels)
    levels = list(dict.fromkeys(labels))
    if len(levels) < 2:
        return np.empty((len(labels), 0)), levels
    index = {lab: i for i, lab in enumerate(levels)}
    idx = np.fromiter((index[lab] for lab in labels), dtype=int, count=len(labels))
    X = (idx[:, None] == np.arange(len(levels) - 1)[None, :]).astype(float)
    X[idx == len(levels) - 1, :] = -1.0
    return X, levels


def sse(X: np.ndarray, y: np.ndarray) -> float:
    """Residual sum of squares of the least-squares fit of y on X."""
    if X.shape[1] == 0:
        return float(y @ y)
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    r = y - X @ beta
    return float(r @ r)


def independent_columns(A: np.ndarray, tol: float = ALIAS_TOL) -> list[int]:
    """Indices of the columns of A that are not combinations of the kept columns before them.

    Greedy in column order on unit-length columns (scale-invariant); A may be a design
    matrix or its compressed ``R`` (same column geometry). Gram-Schmidt, twice, against
    the kept columns only, so a rejected column leaves no trace in later decisions.
    """
    A = np.asarray(A, dtype=float)
    basis = np.empty((A.shape[0], 0))
    keep = []
    for j in range(A.shape[1]):
        norm = float(np.linalg.norm(A[:, j]))
        if norm == 0.0 or not np.isfinite(norm):
            continue
        v = A[:, j] / norm
        for _ in range(2):
            v = v - basis @ (basis.T @ v)
        rest = float(np.linalg.norm(v))
        if rest > tol:
            basis = np.column_stack([basis, v / rest])
            keep.append(j)
    return keep


def first_dependent(X: np.ndarray, tol: float = ALIAS_TOL) -> int | None:
    """Index of the first column of X that is a combination of the ones before it."""
    if X.shape[1] == 0:
        return None
    norms = np.linalg.norm(X, axis=0)
    zero = np.flatnonzero(norms == 0)
    r = qr_r(X / np.where(norms > 0, norms, 1.0))
    d = np.abs(np.diag(r)) if r.shape[0] >= X.shape[1] else \
        np.concatenate([np.abs(np.diag(r)), np.zeros(X.shape[1] - r.shape[0])])
    bad = np.flatnonzero(d <= tol)
    first = [int(i) for i in (bad[:1].tolist() + zero[:1].tolist())]
    return min(first) if first else None


class LeastSquares:
    """``[X y]`` compressed to the R factor of its QR; sums of squares of column subsets.

    ``R`` has at most p+1 rows, so ``sse(cols)`` is independent of the number of runs.
    """

    def __init__(self, X: np.ndarray, y: np.ndarray | None = None):
        """``X`` and ``y``, or (``y`` None) one array whose last column is y (kept, not copied)."""
        if y is None:
            A = X
        else:
            A = np.empty((X.shape[0], X.shape[1] + 1))
            A[:, :-1] = X
            A[:, -1] = y
        self.n, self.p = A.shape[0], A.shape[1] - 1
        self.R = qr_r(A)
        self._cache: dict = {}

    @classmethod
    def streamed(cls, rows, n: int, p: int, chunk: int = 20000) -> LeastSquares:
        """From ``rows(start, stop)`` -> the rows of [X y], a chunk at a time: the R of the
        chunks stacked under the R so far (a tall-skinny QR), so the runs are never held as
        one n x (p+1) array."""
        self = cls.__new__(cls)
        self.n, self.p = n, p
        R = np.zeros((0, p + 1))
        for s in range(0, n, chunk):
            R = qr_r(np.vstack([R, rows(s, min(n, s + chunk))]))
        if R.shape[0] < p + 1:  # fewer runs than columns: pad, R'R is unchanged
            R = np.vstack([R, np.zeros((p + 1 - R.shape[0], p + 1))])
        self.R, self._cache = R, {}
        return self

    @classmethod
    def from_qr(cls, r: np.ndarray, qty: np.ndarray, sse: float) -> LeastSquares:
        """From a QR of X already made: R of [X y] is [[r, Q'y], [0, sqrt(SSE)]]."""
        p = r.shape[1]
        self = cls.__new__(cls)
        self.n, self.p = -1, p
        R = np.zeros((p + 1, p + 1))
        R[:p, :p] = r
        R[:p, p] = qty
        R[p, p] = np.sqrt(max(sse, 0.0))
        self.R, self._cache = R, {}
        return self

    @property
    def total(self) -> float:
        """y'y (the uncorrected total sum of squares)."""
        return float(self.R[:, -1] @ self.R[:, -1])

    def sse(self, cols) -> float:
        """Residual SS of y on the columns ``cols`` (indices, a mask or a slice of X)."""
        if isinstance(cols, slice):
            idx = np.arange(self.p)[cols]
        else:
            idx = np.asarray(cols)
            idx = np.flatnonzero(idx) if idx.dtype == bool else idx.astype(int)
        key = tuple(int(i) for i in np.atleast_1d(idx))
        if key not in self._cache:
            b = self.R[:, -1]
            if not key:
                self._cache[key] = float(b @ b)
            else:
                A = self.R[:, list(key)]
                beta, *_ = np.linalg.lstsq(A, b, rcond=None)
                r = b - A @ beta
                self._cache[key] = float(r @ r)
        return self._cache[key]

    def nested_leverage_and_residuals(self, rows, widths,
                                      chunk: int = 10000) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Hat-matrix diagonals and residuals of y on every leading block of columns at once.

        ``widths``: numbers of leading columns of X (each block of full rank); returns
        ``{w: (h, e)}``, w >= 1. The R of X's first w columns is the leading w x w block of R and
        the first w entries of R's last column are Q_w'y, so with ``z = R^-T x_i`` (one
        triangular solve per chunk of runs for the widest block) the leverage of run i
        under the first w columns is the sum of z_1^2 .. z_w^2 and its fitted value
        the sum of z_j (Q'y)_j up to w: cumulative sums, one pass for every order.
        """
        widths = sorted({int(w) for w in widths})
        out = {w: (np.empty(self.n), np.empty(self.n)) for w in widths}
        if not widths:
            return out
        top = widths[-1]
        r, qty = self.R[:top, :top], self.R[:top, -1]
        starts = [0] + widths[:-1]  # the sums over each block's new columns, then their running sums
        for s in range(0, self.n, chunk):
            block = rows(s, min(self.n, s + chunk))
            # a general solve of the triangular R' (scipy.linalg's triangular one is twice as
            # fast but its import costs a small analysis more than this solve costs a large one)
            z = np.linalg.solve(r.T, block[:, :top].T)
            h = np.cumsum(np.add.reduceat(z * z, starts, axis=0), axis=0)
            z *= qty[:, None]
            fitted = np.cumsum(np.add.reduceat(z, starts, axis=0), axis=0)
            for i, w in enumerate(widths):
                out[w][0][s:s + chunk] = h[i]
                out[w][1][s:s + chunk] = block[:, -1] - fitted[i]
        return out


def pure_error_groups(coded: np.ndarray, blocks: Sequence | None = None) -> np.ndarray:
    """Group index per run: runs at identical settings (rounded to 1e-9) in the same block.

    Groups are numbered in the lexicographic order of their (settings, block) rows, as
    ``np.unique(rows, axis=0)`` numbers them; each column is first turned into integer
    codes and the codes into one integer per run (mixed radix), so the grouping is a
    1-D unique (a 2-D one sorts rows as Python-level records: 0.45 s on 100 000 runs).
    """
    keys = np.round(np.asarray(coded, dtype=float), 9)
    if keys.ndim == 1:
        keys = keys[:, None]
    cols = [np.unique(keys[:, j], return_inverse=True) for j in range(keys.shape[1])]
    codes = [(inv.ravel(), len(u)) for u, inv in cols]
    if blocks is not None:
        u, inv = np.unique(np.asarray([str(b) for b in blocks]), return_inverse=True)
        codes.append((inv.ravel(), len(u)))
    if not codes:
        return np.zeros(keys.shape[0], dtype=int)
    key = np.zeros(keys.shape[0], dtype=np.int64)
    for inv, size in codes:
        key = key * size + inv
        # fewer runs than 2^31: renumber before the radix product could overflow int64
        key = np.unique(key, return_inverse=True)[1].ravel().astype(np.int64)
    return key


def pure_error_ss(y: np.ndarray, groups: np.ndarray) -> tuple[float, int]:
    """(SS, df) of the scatter of y within its groups (two-pass: group means first)."""
    y = np.asarray(y, dtype=float)
    if y.size == 0:
        return 0.0, 0
    counts = np.bincount(groups)
    means = np.bincount(groups, weights=y) / np.maximum(counts, 1)
    r = y - means[groups]
    return float(r @ r), int(y.size - np.count_nonzero(counts))
