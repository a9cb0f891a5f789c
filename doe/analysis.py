"""``analyze``: the whole response-surface analysis of one response, as one object.

Fit summary (which order), optional hierarchical backward reduction, the final fit
(ANOVA, statistics, coefficients, equations, diagnostics), a Box-Cox check, and the
warnings a reviewer would raise. ``doe analyze`` and the report renderer use this.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from doe.coding import Factor
from doe.data import choose_factors
from doe.errors import UserError
from doe.fit import RSMFit, fit_model
from doe.fitsummary import LABELS, FitSummary, TransformCheck, fit_summary, transform_check
from doe.jsonable import records
from doe.reduce import backward_eliminate
from doe.transforms import BoxCoxResult, boxcox_search


@dataclass(frozen=True)
class Analysis:
    """Results of ``analyze``.

    ``fit``: the final RSMFit; ``fit_summary``: Design-Expert's summary table (one row
    per order: sequential p, lack-of-fit p, adjusted and predicted R^2, aliased,
    suggested); ``fit_summary_tables``: the full FitSummary (or None); ``reduction``:
    DataFrame of removed terms with their p-values, in removal order; ``boxcox``:
    the Box-Cox search on the final model (None for a non-positive response);
    ``warnings``: list of str; ``model``: the model asked for; ``data_source``;
    ``transform_check``: for a response with physical bounds, PRESS on the original
    scale untransformed and with the logit between the bounds (None without bounds).
    """

    fit: RSMFit
    fit_summary: pd.DataFrame
    fit_summary_tables: FitSummary | None
    reduction: pd.DataFrame
    boxcox: BoxCoxResult | None
    warnings: list = field(default_factory=list)
    model: str = "quadratic"
    alpha_out: float = 0.1
    data_source: str = ""
    transform_check: TransformCheck | None = None

    def to_dict(self, diagnostics_as=None) -> dict:
        """The JSON object of ``doe analyze --json`` (``diagnostics_as``: see RSMFit.to_dict)."""
        out = self.fit.to_dict(diagnostics_as)
        out["model"] = self.model
        if self.data_source:
            out["data"] = self.data_source
        out["fit_summary"] = records(self.fit_summary)
        if self.fit_summary_tables is not None:
            out["fit_summary_tables"] = self.fit_summary_tables.to_dict()
        out["reduction"] = {"alpha_out": self.alpha_out, "removed": records(self.reduction)}
        out["boxcox"] = self.boxcox.to_dict() if self.boxcox else None
        out["transform_check"] = self.transform_check.to_dict() if self.transform_check else None
        out["warnings"] = list(self.warnings)
        return out

    def json_chunks(self):
        """``json.dumps(self.to_dict(), allow_nan=False)`` as pieces of text, the per-run
        rows written by doe.diagnostics.diagnostics_json (the same text, without a dict per
        run: 100 000 runs took 2.3 s and 75 MB through dicts)."""
        import json
        import uuid

        from doe.diagnostics import diagnostics_json

        token = json.dumps(f"diagnostics-{uuid.uuid4().hex}")
        text = json.dumps(self.to_dict(diagnostics_as=json.loads(token)), allow_nan=False, default=_json_default)
        head, tail = text.split(token)
        yield head
        yield from diagnostics_json(self.fit.diagnostics())
        yield tail


def _json_default(v):
    if isinstance(v, np.generic):
        return v.item()
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")



#: runs from which the analysis holds BLAS to one thread (see analyze)
_ONE_THREAD_RUNS = 2000


def summary_table(fs: FitSummary) -> pd.DataFrame:
    """Design-Expert's Fit Summary: Source, sequential p, lack-of-fit p, Adj/Pred R^2."""
    seq = {r["source"].split(" vs ")[0]: r for r in fs.sequential.to_dict(orient="records")}
    lof = {r["source"]: r for r in fs.lack_of_fit.to_dict(orient="records")}
    rows = []
    for r in fs.model_stats.to_dict(orient="records"):
        name = r["source"]
        if name == "Mean":
            continue
        order = {v: k for k, v in LABELS.items()}[name]
        rows.append({"source": name, "sequential_p": seq.get(name, {}).get("p", np.nan),
                     "lack_of_fit_p": lof.get(name, {}).get("p", np.nan), "adj_r2": r["adj_r2"],
                     "pred_r2": r["pred_r2"], "aliased": bool(r["aliased"]),
                     "suggested": order == fs.suggested})
    return pd.DataFrame(rows, columns=["source", "sequential_p", "lack_of_fit_p", "adj_r2", "pred_r2",
                                       "aliased", "suggested"])


def _default_block(data: pd.DataFrame, block):
    if block is False:
        return None, []
    if block is None and "block" in data.columns and data["block"].nunique() > 1:
        return "block", ["blocks taken from the plan's block column (--no-block, or block=False, ignores it)"]
    return block, []


def analyze(data: pd.DataFrame, response: str, factors: Sequence[Factor] | None = None,
            model="quadratic", block=None, reduce: bool = False, alpha_out: float = 0.1,
            transform=None, ss_type: str = "partial", alpha: float = 0.05,
            curvature: str = "separate", bounds: tuple | None = None) -> Analysis:
    """Analyse ``response`` in ``data`` (factor columns in actual units).

    ``model``: a model name, a term list, or ``auto`` (the fit summary's suggestion).
    ``factors``: None to find them as doe.data.choose_factors does. ``block``: a column
    name, None (the plan's ``block`` column when it varies) or False (no blocks).
    ``reduce``: hierarchical backward elimination with ``alpha_out``. ``curvature``:
    ``separate`` (Design-Expert's Curvature row for a two-level factorial with centre
    points) or ``pooled`` (left in lack of fit, as R's rsm). ``bounds``: the response's
    physical (LOW, HIGH), e.g. (0, 100) for a percentage: the fit summary then weighs
    the logit between them against the untransformed fit (``transform_check``).
    """
    # One BLAS thread for a large table: its QRs and products are too thin to gain from a
    # second thread, and OpenBLAS's idle threads spin (100 000 runs on the shared 2-core
    # machine: 12.3 s CPU and 47 s wall with 2 threads, 4.1 s and 18 s with 1; see
    # docs/analysis.md). Not for a small one: BLAS stays on one thread there anyway, and
    # threadpoolctl's scan of the loaded libraries costs 0.04 s.
    limit = contextlib.nullcontext()
    if len(data) >= _ONE_THREAD_RUNS:
        from threadpoolctl import threadpool_limits

        limit = threadpool_limits(1, user_api="blas")
    # an overflow shows up as a non-finite fit, refused in one line below, not as numpy noise
    with np.errstate(over="ignore", invalid="ignore"), limit:
        return _analyze(data, response, factors, model, block, reduce, alpha_out, transform,
                        ss_type, alpha, curvature, bounds)


def _analyze(data, response, factors, model, block, reduce, alpha_out, transform, ss_type,
             alpha, curvature="separate", bounds=None) -> Analysis:
    warnings: list[str] = []
    if factors is None:
        choice = choose_factors(data, [response], exclude=[block] if isinstance(block, str) else [])
        factors = list(choice.factors)
        warnings += list(choice.warnings)
    factors = list(factors)
    block, notes = _default_block(data, block)
    warnings += notes
    if not 0 < alpha_out < 1:
        raise UserError(f"alpha-out {alpha_out!r} must be between 0 and 1, e.g. 0.1")
    fs_tables = None
    if not any(f.categorical for f in factors):
        fs_tables = fit_summary(data, response, factors, block=block, transform=transform, alpha=alpha)
    summary = summary_table(fs_tables) if fs_tables is not None else pd.DataFrame()
    chosen = model
    if isinstance(model, str) and model.strip().lower() == "auto":
        if fs_tables is None:
            raise UserError("model 'auto' needs numeric factors; give --model for a categorical study")
        chosen = fs_tables.suggested
        if chosen == "mean":
            warnings.append("fit summary: no polynomial order is significant; the mean model is suggested")
            chosen = "linear"
        warnings.append(f"model chosen by the fit summary: {chosen}")
    reduction = pd.DataFrame(columns=["term", "p"])
    if reduce:
        red = backward_eliminate(data, response, factors, chosen, block=block, transform=transform,
                                 alpha_out=alpha_out)
        reduction = red.to_frame()
        final_terms = red.fit.term_names[1:] or "mean"
        fit = fit_model(data, response, factors, final_terms, block=block, transform=transform,
                        ss_type=ss_type, curvature=curvature)
    else:
        fit = fit_model(data, response, factors, chosen, block=block, transform=transform, ss_type=ss_type,
                        curvature=curvature)
    _check_finite(fit, response, transform)
    boxcox = None
    if np.all(fit.y_raw > 0) and fit.df_resid > 1:
        boxcox = boxcox_search(fit.y_raw, fit.X, q=fit.q)
    warnings += review(fit, boxcox, alpha)
    check = None
    if bounds is not None and not any(f.categorical for f in factors):
        check = transform_check(data, response, factors, fit.term_names[1:] or "mean", bounds, block=block,
                                current=fit.transform, curvature=curvature)
        warnings += _bounds_review(fit, check)
    label = model if isinstance(model, str) else ",".join(model)
    return Analysis(fit, summary, fs_tables, reduction, boxcox, warnings, label, alpha_out,
                    str(data.attrs.get("source", "")), check)


def _bounds_review(fit: RSMFit, check: TransformCheck) -> list[str]:
    """What the physical bounds say about the fit: predictions beyond them, a better logit."""
    out = []
    lo, hi = check.bounds
    pred = fit.transform.inverse(fit.fitted)
    if np.any(pred > hi + 1e-9) or np.any(pred < lo - 1e-9):
        out.append(f"fitted values leave the physical bounds [{lo:g}, {hi:g}] "
                   f"(from {pred.min():.4g} to {pred.max():.4g})")
    t = check.table.set_index("transform")
    if check.better != fit.transform.label and np.isfinite(t.loc[fit.transform.label, "press"]):
        out.append(f"bounded response: transform {check.better} fits better than {fit.transform.label} "
                   f"(PRESS on the original scale {t.loc[check.better, 'press']:.4g} against "
                   f"{t.loc[fit.transform.label, 'press']:.4g}); consider transform = \"{check.better}\"")
    return out


def _check_finite(fit: RSMFit, response: str, transform) -> None:
    """Responses near the float limit (1e306) or a transform that overflows give NaN fits."""
    sigma = float(getattr(fit, "sigma", 0.0))
    if np.all(np.isfinite(fit.coef)) and np.isfinite(sigma):
        return
    biggest = float(np.nanmax(np.abs(fit.y_raw))) if np.size(fit.y_raw) else float("nan")
    how = f" with transform {transform}" if transform else ""
    raise UserError(f"response {response}: the fit is not finite{how} (largest |value| {biggest:.3g}); "
                    "rescale the response (other units) or choose another transform")


def _p(p: float) -> str:
    """A p-value as Design-Expert prints it in prose: ``< 0.0001`` or ``= 0.0123``."""
    return "< 0.0001" if p < 1e-4 else f"= {p:.4f}"


def review(fit: RSMFit, boxcox: BoxCoxResult | None, alpha: float = 0.05) -> list[str]:
    """Warnings a reviewer (or Design-Expert) would raise about this fit."""
    out = []
    a = fit.anova().set_index("source")
    s = fit.fit_stats()
    if fit.lack_of_fit_note:
        out.append(fit.lack_of_fit_note)
    elif "Lack of Fit" in a.index and a.loc["Lack of Fit", "p"] < alpha:
        out.append(f"lack of fit is significant (p {_p(a.loc['Lack of Fit', 'p'])}): the model misses "
                   "structure in the data; try a higher order or a transform")
    if fit.df_resid == 0:
        out.append("no residual degrees of freedom: F tests and intervals are not available")
    if np.isfinite(s["pred_r2"]) and np.isfinite(s["adj_r2"]) and s["adj_r2"] - s["pred_r2"] > 0.2:
        out.append(f"Predicted R^2 ({s['pred_r2']:.4f}) is not within 0.2 of Adjusted R^2 "
                   f"({s['adj_r2']:.4f}): look for outliers, or reduce the model")
    if np.isfinite(s["adeq_precision"]) and s["adeq_precision"] < 4:
        out.append(f"Adeq Precision {s['adeq_precision']:.2f} < 4: the signal is weak against the noise")
    vif = fit.coefficients().set_index("term")["vif"].iloc[1:]
    high = vif[vif > 10]
    if len(high):
        out.append("ill-conditioned: VIF > 10 for " + ", ".join(f"{t} ({v:.1f})" for t, v in high.items()))
    d = fit.diagnostics()
    if d["outlier"].any():
        out.append("outlier runs (externally studentized residual beyond the Bonferroni limit): "
                   + ", ".join(str(r) for r in d.loc[d["outlier"], "run"]))
    high = [t for t, term in zip(fit.term_names[1:], fit.terms) if max(term, default=0) > 4]
    if high:
        X = fit.X / np.linalg.norm(fit.X, axis=0)
        out.append(f"term(s) of power above 4 ({', '.join(high)}): the condition number of the model "
                   f"matrix (unit columns) is {np.linalg.cond(X):.3g}; high powers are nearly collinear, "
                   "so check the fit with confirmation runs")
    if not fit.is_hierarchical():
        out.append("the model is not hierarchical: the actual-units equation depends on the coding")
    if fit.curvature and "Curvature" in a.index and a.loc["Curvature", "p"] < alpha:
        out.append(f"curvature is significant (p {_p(a.loc['Curvature', 'p'])}): augment to a "
                   "response-surface design to fit square terms")
    if boxcox is not None and fit.transform.kind == "none" and boxcox.recommended != "none":
        out.append(f"Box-Cox: lambda = {boxcox.lam_best:.2f} (95% CI {boxcox.ci_low:.2f} to "
                   f"{boxcox.ci_high:.2f}) excludes 1; consider --transform {boxcox.recommended}")
    y = fit.y_raw
    if np.all(y > 0) and y.max() / y.min() > 10 and fit.transform.kind == "none":
        out.append(f"the response spans a ratio of {y.max() / y.min():.1f} (> 10): a transform may help")
    return out
