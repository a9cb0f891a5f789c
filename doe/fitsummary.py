"""Design-Expert's Fit Summary: which polynomial order do the data support?

Three tables over the orders mean, linear, 2FI, quadratic, cubic:
* sequential model sums of squares (type I): each order's extra SS over the one below,
  F = (extra MS) / (residual MS of that order's model);
* lack-of-fit tests per order (needs replicated runs);
* model summary statistics per order (Std. Dev., R^2, Adj R^2, Pred R^2, PRESS).
An order whose new terms cannot all be estimated from the runs is marked aliased; its
SS then counts only the estimable columns. The suggested order is the highest
non-aliased one whose extra terms are significant (p < alpha), as Design-Expert suggests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from doe.dist import f_sf
from doe.errors import UserError
from doe.fit import fit_model
from doe.jsonable import records
from doe.matrix import LeastSquares, independent_columns
from doe.terms import MODEL_ORDERS, model_matrix, model_terms

#: runs per chunk when the runs are streamed through the QR: a 5 000-row chunk stays in
#: cache (measured on 100 000 x 86, one BLAS thread: 0.19 s CPU, 0.35 s with 20 000 rows)
_CHUNK = 5000

LABELS = {"mean": "Mean", "linear": "Linear", "2fi": "2FI", "quadratic": "Quadratic", "cubic": "Cubic"}


@dataclass(frozen=True)
class FitSummary:
    """``sequential``, ``lack_of_fit`` and ``model_stats`` DataFrames; ``suggested`` order."""

    sequential: pd.DataFrame
    lack_of_fit: pd.DataFrame
    model_stats: pd.DataFrame
    suggested: str
    alpha: float

    def to_dict(self) -> dict:
        return {"sequential": records(self.sequential), "lack_of_fit": records(self.lack_of_fit),
                "model_stats": records(self.model_stats), "suggested": self.suggested, "alpha": self.alpha}


def fit_summary(data: pd.DataFrame, response: str, factors, block: str | None = None,
                transform=None, alpha: float = 0.05) -> FitSummary:
    """Fit summary of ``response`` (see the module docstring).

    Each order's terms extend the order below (doe.terms lists them linear, 2FI, pure
    quadratic, cubic), so one compressed least squares of the nuisance columns and the
    cubic terms answers every order: its sums of squares are those of column prefixes.
    """
    base = fit_model(data, response, factors, "mean", block=block, transform=transform, curvature=False)
    y, n = base.y, base.n
    if any(f.categorical for f in factors):
        raise UserError("the fit summary is for numeric factors; fit a categorical model with --model")
    k = len(factors)
    nuisance = base.X  # intercept + block columns
    nb = nuisance.shape[1]
    ss_pe, df_pe = base.pure_error
    all_terms = model_terms("cubic", k)
    width_all = nb + len(all_terms)

    def rows(start, stop):
        """Rows of [nuisance | cubic terms | y], made on demand (the runs never as one big array)."""
        A = np.empty((stop - start, width_all + 1))
        A[:, :nb] = nuisance[start:stop]
        model_matrix(base.coded[start:stop], all_terms, intercept=False, out=A[:, nb:-1])
        A[:, -1] = y[start:stop]
        return A

    ls = LeastSquares.streamed(rows, n, width_all, chunk=_CHUNK)
    # which columns can be estimated, greedily in order, decided on the compressed R
    estimable = set(independent_columns(ls.R[:, :-1]))
    seq, lof, summ = [], [], []
    seq.append({"source": "Mean vs Total", "ss": float(n * y.mean() ** 2), "df": 1,
                "ms": float(n * y.mean() ** 2), "f": np.nan, "p": np.nan, "aliased": False})
    nuis_cols = list(range(nb))
    if base.block_names:
        ss_b = ls.sse([0]) - ls.sse(nuis_cols)
        df_b = nb - 1
        seq.append({"source": "Block vs Mean", "ss": ss_b, "df": df_b, "ms": ss_b / df_b,
                    "f": np.nan, "p": np.nan, "aliased": False})
    prev_cols, prev_sse = nuis_cols, ls.sse(nuis_cols)
    prev_label = "Block" if base.block_names else "Mean"
    suggested = "mean"
    sst = float(np.sum((y - y.mean()) ** 2))
    ss_block = sst - prev_sse
    aliased_seen = False
    # the orders whose columns are all estimable are leading blocks of the cubic's columns:
    # their leverages and residuals come from one more pass over the runs (doe/matrix.py)
    full = [nb + len(model_terms(order, k)) for order in MODEL_ORDERS]
    full = [w for w in full if all(j < nb or j in estimable for j in range(w)) and n - w > 0]
    nested = ls.nested_leverage_and_residuals(rows, full, chunk=_CHUNK)
    for order in MODEL_ORDERS:
        width = nb + len(model_terms(order, k))
        cols = [j for j in range(width) if j < nb or j in estimable]
        aliased = len(cols) < width
        df_res = n - len(cols)
        now = ls.sse(cols)
        if order != "mean":
            df = len(cols) - len(prev_cols)
            extra = prev_sse - now
            ms_res = now / df_res if df_res > 0 else np.nan
            if df > 0 and df_res > 0 and ms_res > 0:
                f = (extra / df) / ms_res
                p = float(f_sf(f, df, df_res))
            else:
                f = p = np.nan
            seq.append({"source": f"{LABELS[order]} vs {prev_label}", "ss": extra, "df": df,
                        "ms": extra / df if df else np.nan, "f": f, "p": p, "aliased": aliased})
            if not aliased and not aliased_seen and np.isfinite(p) and p < alpha:
                suggested = order
            prev_label = LABELS[order]
        aliased_seen = aliased_seen or aliased
        if df_pe > 0:
            df_lof = df_res - df_pe
            ss_lof = now - ss_pe
            if df_lof > 0:
                f = (ss_lof / df_lof) / (ss_pe / df_pe) if ss_pe > 0 else np.nan
                p = float(f_sf(f, df_lof, df_pe)) if np.isfinite(f) else np.nan
                lof.append({"source": LABELS[order], "ss": ss_lof, "df": df_lof, "ms": ss_lof / df_lof,
                            "f": f, "p": p, "aliased": aliased})
        stats_row = {"source": LABELS[order], "std_dev": np.nan, "r2": np.nan, "adj_r2": np.nan,
                     "pred_r2": np.nan, "press": np.nan, "aliased": aliased}
        if not aliased and df_res > 0:
            h, e = nested[len(cols)]
            stats_row.update(_order_stats(h, e, len(cols) - nb, now, df_res, sst - ss_block))
        summ.append(stats_row)
        prev_cols, prev_sse = cols, now
    seq.append({"source": "Residual", "ss": prev_sse, "df": n - len(prev_cols),
                "ms": prev_sse / (n - len(prev_cols)) if n > len(prev_cols) else np.nan,
                "f": np.nan, "p": np.nan, "aliased": False})
    seq.append({"source": "Total", "ss": float(y @ y), "df": n, "ms": float(y @ y) / n,
                "f": np.nan, "p": np.nan, "aliased": False})
    if df_pe > 0:
        lof.append({"source": "Pure Error", "ss": ss_pe, "df": df_pe, "ms": ss_pe / df_pe,
                    "f": np.nan, "p": np.nan, "aliased": False})
    columns = ["source", "ss", "df", "ms", "f", "p", "aliased"]
    return FitSummary(pd.DataFrame(seq, columns=columns), pd.DataFrame(lof, columns=columns),
                      pd.DataFrame(summ), suggested, alpha)


def _order_stats(h, e, df_model, sse_now, df_res, total) -> dict:
    """Std. Dev., R^2, Adj R^2, Pred R^2 and PRESS of one order, as fit_statistics gives them.

    ``h``, ``e``: leverages and residuals of the order's fit; ``total``: Model + Residual SS
    (the corrected total less the blocks).
    """
    sd = float(np.sqrt(sse_now / df_res))
    with np.errstate(divide="ignore", invalid="ignore"):
        press = float(np.sum((e / (1.0 - h)) ** 2)) if np.all(h < 1 - 1e-10) else float("nan")
    if total > 0:
        r2 = 1.0 - sse_now / total
        adj = 1.0 - (sse_now / df_res) / (total / (df_model + df_res))
        pred = 1.0 - press / total
    else:
        r2 = adj = pred = float("nan")
    return {"std_dev": sd, "r2": r2, "adj_r2": adj, "pred_r2": pred, "press": press}


@dataclass(frozen=True)
class TransformCheck:
    """The untransformed fit against the logit between the response's physical bounds.

    ``table``: one row per transform with ``press`` and ``pred_r2`` on the original
    scale (leave-one-out predictions turned back to response units, so the two are
    comparable) and ``note``; ``better``: the label with the smaller PRESS;
    ``bounds``: the physical (LOW, HIGH); ``logit``: the logit label used (its bounds
    are widened by 1 % of the range where the data reach a bound, since the logit of
    a value on its bound is infinite).
    """

    table: pd.DataFrame
    better: str
    bounds: tuple
    logit: str

    def to_dict(self) -> dict:
        return {"bounds": list(self.bounds), "logit": self.logit, "better": self.better,
                "table": records(self.table)}


def logit_for_bounds(y, bounds) -> str:
    """``logit:LOW:HIGH`` for the physical bounds, widened where the data reach them."""
    lo, hi = (float(b) for b in bounds)
    y = np.asarray(y, dtype=float)
    pad = 0.01 * (hi - lo)
    lo2 = lo - pad if np.any(y <= lo) else lo
    hi2 = hi + pad if np.any(y >= hi) else hi
    return f"logit:{lo2:g}:{hi2:g}"


def loo_press_original(fit) -> float:
    """PRESS in response units: leave-one-out predictions of the analysed scale turned back."""
    h = fit.leverage
    if not np.all(h < 1 - 1e-10):
        return float("nan")
    loo = fit.y - fit.residuals / (1.0 - h)
    with np.errstate(over="ignore", invalid="ignore"):
        back = fit.transform.inverse(loo)
    return float(np.sum((fit.y_raw - back) ** 2))


def transform_check(data: pd.DataFrame, response: str, factors, model, bounds, block=None,
                    current=None, curvature="separate") -> TransformCheck:
    """Fit ``model`` untransformed, with the logit between ``bounds`` (and ``current``, the
    transform asked for, if another) and compare PRESS on the original scale."""
    lo, hi = (float(b) for b in bounds)
    if not lo < hi:
        raise UserError(f"bounds of {response}: LOW {lo:g} must be below HIGH {hi:g}")
    y = pd.to_numeric(data[response], errors="coerce").to_numpy(dtype=float)
    logit = logit_for_bounds(y, (lo, hi))
    labels = ["none", logit]
    cur = getattr(current, "label", current)
    if cur and cur not in labels:
        labels.append(str(cur))
    sst = float(np.sum((y - y.mean()) ** 2))
    rows = []
    for label in labels:
        note = ""
        try:
            fit = fit_model(data, response, factors, model, block=block, transform=label, curvature=curvature)
            press = loo_press_original(fit)
        except UserError as exc:
            press, note = float("nan"), str(exc)
        if label == logit and logit != f"logit:{lo:g}:{hi:g}":
            note = note or f"the data reach the bounds {lo:g}/{hi:g}: logit bounds widened by 1 % of the range"
        rows.append({"transform": label, "press": press,
                     "pred_r2": 1.0 - press / sst if sst > 0 and np.isfinite(press) else float("nan"),
                     "note": note})
    table = pd.DataFrame(rows, columns=["transform", "press", "pred_r2", "note"])
    finite = table[np.isfinite(table["press"])]
    better = str(finite.loc[finite["press"].idxmin(), "transform"]) if len(finite) else "none"
    return TransformCheck(table, better, (lo, hi), logit)
