"""D-optimal designs for a given model from a candidate set (Fedorov exchange).

The determinant of X'X is maximised over ``runs`` points chosen from the candidate
rows (Fedorov 1972; Atkinson, Donev & Tobias, Optimum Experimental Designs, ch. 12).
An exchange of design row x_i for candidate x_j multiplies det(X'X) by
1 + Delta, Delta = d(x_j) - d(x_i) - d(x_i) d(x_j) + d(x_i, x_j)^2, with
d(x, y) = f(x)' (X'X)^-1 f(y); the best exchange is made while Delta > 0.
Several random starts from ``seed``; the best is kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from doe.designs._base import CodedDesign, check_count
from doe.errors import UserError
from doe.terms import model_matrix


def _logdet(x: np.ndarray) -> float:
    sign, value = np.linalg.slogdet(x.T @ x)
    return value if sign > 0 else -np.inf


def _fedorov(f: np.ndarray, chosen: np.ndarray, distinct: bool, max_iter: int = 500) -> np.ndarray:
    p = f.shape[1]
    for _ in range(max_iter):
        x = f[chosen]
        m = x.T @ x + 1e-10 * np.eye(p)
        minv = np.linalg.inv(m)
        d_cand = np.einsum("ij,jk,ik->i", f, minv, f)
        d_design = d_cand[chosen]
        cross = f[chosen] @ minv @ f.T  # d(x_i, x_j)
        delta = d_cand[None, :] - d_design[:, None] - d_design[:, None] * d_cand[None, :] + cross**2
        if distinct:
            delta[:, chosen] = -np.inf
        i, j = np.unravel_index(np.argmax(delta), delta.shape)
        if not delta[i, j] > 1e-10:
            break
        chosen = chosen.copy()
        chosen[i] = j
    return chosen


def d_optimal(candidates: np.ndarray, terms: Sequence, runs: int, seed: int, starts: int = 10,
              distinct: bool = True) -> CodedDesign:
    """``runs`` rows of ``candidates`` (coded, n x k) maximising det(X'X) for ``terms``."""
    candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
    f = model_matrix(candidates, terms)
    p = f.shape[1]
    runs = check_count(runs, "doptimal: runs", 1)
    if runs < p:
        raise UserError(f"doptimal: the model has {p} coefficients, so it needs at least {p} runs, not {runs}")
    if distinct and runs > len(candidates):
        raise UserError(f"doptimal: {runs} distinct runs asked from {len(candidates)} candidates; "
                        "add candidate levels or allow replicates (distinct = false)")
    if np.linalg.matrix_rank(f) < p:
        raise UserError("doptimal: the candidate set cannot estimate every model term; "
                        "use more levels or a smaller model")
    rng = np.random.default_rng(seed)
    best, best_value = None, -np.inf
    for _ in range(check_count(starts, "doptimal: starts", 1)):
        start = rng.choice(len(candidates), runs, replace=not distinct)
        chosen = _fedorov(f, start, distinct)
        value = _logdet(f[chosen])
        if value > best_value + 1e-12:
            best, best_value = chosen, value
    if best is None or not np.isfinite(best_value):
        raise UserError("doptimal: no non-singular design found; add runs or candidate points")
    best = np.sort(best)
    info = {"log_det": float(best_value), "d_criterion": float(np.exp(best_value / p) / runs),
            "candidates": int(len(candidates)), "starts": int(starts)}
    return CodedDesign(candidates[best], ("optimal",) * runs, np.ones(runs, int), info)
