"""Per-run regression diagnostics of an RSMFit (Design-Expert's Diagnostics report).

With leverage h_i (diagonal of the hat matrix, blocks included), residual e_i,
residual mean square s^2, p coefficients and n runs:
internally studentized r_i = e_i / (s sqrt(1 - h_i));
externally studentized t_i = r_i sqrt((n - p - 1) / (n - p - r_i^2));
Cook's distance D_i = r_i^2 h_i / (p (1 - h_i)); DFFITS_i = t_i sqrt(h_i / (1 - h_i)).
A run is flagged an outlier when |t_i| exceeds the two-sided Bonferroni t limit
t(1 - alpha / (2 n), n - p - 1), alpha = 0.05 (the limits of Design-Expert's
externally-studentized-residual plot). Runs with leverage 1 get NaN. When the
residual standard deviation is at the round-off level of the response (an exact fit,
``sigma <= ROUNDOFF * max |y|``), the studentized residuals are ratios of rounding
errors: no run is flagged.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from doe.dist import t_ppf

ROUNDOFF = 1e-9


def outlier_limit(n: int, df: int, alpha: float = 0.05) -> float:
    """Bonferroni-corrected two-sided t limit for n externally studentized residuals."""
    return float(t_ppf(1 - alpha / (2 * n), df)) if df > 0 else float("nan")


def run_diagnostics(fit, alpha: float = 0.05) -> pd.DataFrame:
    """One row per run: run, actual, predicted, residual, leverage, studentized
    residuals, Cook's distance, DFFITS, outlier. ``actual``/``predicted`` are in
    response units; ``residual`` and the statistics in the analysed scale."""
    n, p = fit.n, fit.X.shape[1]
    h = fit.leverage.copy()
    e = fit.residuals
    s = fit.sigma
    ok = h < 1 - 1e-10
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(ok, e / (s * np.sqrt(1 - h)), np.nan)
        df_ext = n - p - 1
        t = r * np.sqrt(df_ext / np.maximum(n - p - r ** 2, 1e-300)) if df_ext > 0 else np.full(n, np.nan)
        cooks = r ** 2 * h / (p * (1 - h))
        dffits = t * np.sqrt(h / (1 - h))
    limit = outlier_limit(n, df_ext, alpha)
    if not s > ROUNDOFF * float(np.max(np.abs(fit.y))):
        limit = np.inf
    return pd.DataFrame({
        "run": fit.run_labels,
        "actual": fit.y_raw,
        "predicted": fit.transform.inverse(fit.fitted),
        "residual": e,
        "leverage": h,
        "studentized_internal": r,
        "studentized_external": t,
        "cooks_d": cooks,
        "dffits": dffits,
        "outlier": np.nan_to_num(np.abs(t), nan=0.0) > limit,
    })


class _Null:
    """Stands for a non-finite float in a %-format: its repr is JSON's null."""

    def __repr__(self) -> str:
        return "null"


_NULL = _Null()


def diagnostics_json(d: pd.DataFrame, chunk: int = 10000):
    """``json.dumps(doe.jsonable.records(d))`` in pieces of text, a chunk of runs per
    %-format (floats by ``repr``, as json writes them; non-finite ones as null)."""
    cols = list(d.columns)
    runs = d["run"].tolist()
    if d["run"].dtype.kind not in "iu" and not all(type(v) is int for v in runs):
        # labels: each encoded as json encodes it
        from doe.jsonable import jsonable

        runs = [json.dumps(jsonable(v)) for v in runs]
    parts, columns = [], []
    for c in cols:
        if c == "run":
            parts.append("%s")
            columns.append(np.asarray(runs, dtype=object))
        elif c == "outlier":
            parts.append("%s")
            columns.append(np.where(d[c].to_numpy(dtype=bool), "true", "false").astype(object))
        else:
            v = d[c].to_numpy(dtype=float)
            o = v.astype(object)
            o[~np.isfinite(v)] = _NULL
            parts.append("%r")
            columns.append(o)
    row = "{" + ", ".join(f"{json.dumps(str(c))}: {p}" for c, p in zip(cols, parts)) + "}"
    n = len(d)
    yield "["
    for s in range(0, n, chunk):
        m = min(n, s + chunk) - s
        table = np.empty((m, len(cols)), dtype=object)
        for j, col in enumerate(columns):
            table[:, j] = col[s:s + m]
        yield (", " if s else "") + ", ".join([row] * m) % tuple(table.ravel())
    yield "]"
