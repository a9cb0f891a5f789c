"""Orthogonal-array (Taguchi) studies: range analysis and the ANOVA with empty columns as error.

Range analysis, per factor column j and level l: ``K_jl`` is the sum of the response
over the runs at level l, ``k_jl = K_jl / r_jl`` the mean (r runs per level); the range
``R_j = max_l k_jl - min_l k_jl`` ranks the factors (largest R = strongest), and the
best level of each factor is the one with the largest (maximise) or smallest
(minimise) k.

ANOVA: ``SS_j = sum_l r_jl (k_jl - ybar)^2`` with ``L_j - 1`` df; the columns of the
array left empty (no factor assigned) estimate error, pooled: SS_e = sum of their SS.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from doe.data import numeric_column
from doe.errors import UserError


@dataclass(frozen=True)
class RangeAnalysis:
    """``levels``: rows factor, level, n, K, k_bar; ``ranges``: factor, R, rank,
    best_level; ``goal``: maximise or minimise; ``best``: factor -> best level."""

    levels: pd.DataFrame
    ranges: pd.DataFrame
    goal: str
    best: dict

    def to_dict(self) -> dict:
        return {"goal": self.goal, "levels": self.levels.to_dict(orient="records"),
                "ranges": self.ranges.to_dict(orient="records"), "best": dict(self.best)}


def _levels(df: pd.DataFrame, col: str) -> pd.Series:
    if col not in df.columns:
        raise UserError(f"orthogonal array column {col!r} is not in the data (columns: {', '.join(df.columns)})")
    s = df[col]
    if s.isna().any():
        i = int(np.flatnonzero(s.isna().to_numpy())[0])
        raise UserError(f"row {i + 1}, column {col}: level is missing")
    if s.nunique() < 2:
        raise UserError(f"column {col}: has a single level ({s.iloc[0]!r}); it cannot be analysed")
    return s


def range_analysis(data: pd.DataFrame, columns: Sequence[str], response: str,
                   goal: str = "maximize") -> RangeAnalysis:
    """Range (extreme-difference) analysis of an orthogonal-array experiment.

    ``goal``: maximize or minimize (max, maximise, min, minimise accepted)."""
    goal = {"max": "maximize", "maximise": "maximize", "min": "minimize", "minimise": "minimize"}.get(goal, goal)
    if goal not in ("maximize", "minimize"):
        raise UserError(f"goal {goal!r}: use maximize or minimize")
    y = numeric_column(data, response)
    rows, ranges, best = [], [], {}
    for col in columns:
        s = _levels(data, col)
        kbars = {}
        for level in sorted(s.unique(), key=lambda v: (str(type(v)), v)):
            mask = (s == level).to_numpy()
            K = float(y[mask].sum())
            kbars[level] = K / mask.sum()
            rows.append({"factor": col, "level": _plain(level), "n": int(mask.sum()), "K": K, "k_bar": kbars[level]})
        chooser = max if goal == "maximize" else min
        lvl = chooser(kbars, key=lambda level: kbars[level])
        best[col] = _plain(lvl)
        ranges.append({"factor": col, "R": max(kbars.values()) - min(kbars.values()), "best_level": _plain(lvl)})
    rdf = pd.DataFrame(ranges)
    rdf["rank"] = rdf["R"].rank(ascending=False, method="min").astype(int)
    return RangeAnalysis(pd.DataFrame(rows), rdf[["factor", "R", "rank", "best_level"]], goal, best)


def _plain(v):
    return v.item() if isinstance(v, np.generic) else v


def orthogonal_anova(data: pd.DataFrame, columns: Sequence[str], response: str,
                     error_columns: Sequence[str] = ()) -> pd.DataFrame:
    """ANOVA of an orthogonal array: a row per factor column, ``Error`` pooled from
    ``error_columns`` (the empty columns) plus any residual the array leaves, ``Total``."""
    y = numeric_column(data, response)
    ybar = y.mean()
    sst = float(np.sum((y - ybar) ** 2))

    def col_ss(col: str) -> tuple[float, int]:
        s = _levels(data, col)
        ss = 0.0
        for level in s.unique():
            mask = (s == level).to_numpy()
            ss += mask.sum() * (y[mask].mean() - ybar) ** 2
        return float(ss), int(s.nunique() - 1)

    factor_rows: list[tuple[str, float, int]] = [(c, *col_ss(c)) for c in columns]
    ss_e = sum(col_ss(c)[0] for c in error_columns)
    df_e = sum(col_ss(c)[1] for c in error_columns)
    # what the array leaves unexplained beyond the listed columns (replicates, unlisted columns)
    leftover_df = (len(y) - 1) - sum(r[2] for r in factor_rows) - df_e
    leftover_ss = sst - sum(r[1] for r in factor_rows) - ss_e
    if leftover_df > 0:
        ss_e, df_e = ss_e + max(leftover_ss, 0.0), df_e + leftover_df
    if df_e == 0:
        raise UserError("no error degrees of freedom: name the array's empty columns (error_columns) "
                        "or replicate runs")
    ms_e = ss_e / df_e
    out = []
    for c, ss, df in factor_rows:
        f = (ss / df) / ms_e if ms_e > 0 else np.nan
        out.append({"source": c, "ss": ss, "df": df, "ms": ss / df, "f": f,
                    "p": float(stats.f.sf(f, df, df_e)) if np.isfinite(f) else np.nan})
    out.append({"source": "Error", "ss": ss_e, "df": df_e, "ms": ms_e, "f": np.nan, "p": np.nan})
    out.append({"source": "Total", "ss": sst, "df": len(y) - 1, "ms": np.nan, "f": np.nan, "p": np.nan})
    return pd.DataFrame(out, columns=["source", "ss", "df", "ms", "f", "p"])
