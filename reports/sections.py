"""The report's content, section by section, as document blocks (reports.render).

Reads ``doe`` result objects (an ``Analysis`` with ``.fit``, or an ``RSMFit`` alone)
and study metadata; computes nothing statistical itself except what is only for
display (the outlier and Cook's distance limits drawn on the plots).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats

import reports.figures as F
import reports.model_graphs as G
from doe.diagnostics import outlier_limit
from reports.render import (
    Block,
    FigureGrid,
    Heading,
    Notes,
    Paragraph,
    Preformatted,
    TableBlock,
    TableRow,
    safe_stem,
)
from reports.tables import (
    anova_table,
    coefficients_table,
    equation_lines,
    equation_table,
    fit_stats_table,
    fmt_fixed,
    fmt_general,
    fmt_p,
    frame_table,
    mapping_table,
)


def fit_of(analysis):
    """The RSMFit of an Analysis (or the fit itself)."""
    return getattr(analysis, "fit", analysis)


def response_label(fit, units: Mapping[str, str] | None = None) -> str:
    unit = (units or {}).get(fit.response, "")
    return f"{fit.response} [{unit}]" if unit else str(fit.response)


# -- design -------------------------------------------------------------------------
def design_blocks(fits: Sequence, *, data: pd.DataFrame | None, study_meta: Mapping | None,
                  units: Mapping[str, str] | None = None) -> list[Block]:
    """Design summary (type, factors with units and levels, runs, blocks, centre points)
    and the run table with every response."""
    fit = fits[0]
    meta = dict(study_meta or {})
    coded = np.asarray(fit.coded, float)
    numeric = [j for j, f in enumerate(fit.factors) if not f.categorical]
    centre = int(np.sum(np.all(np.abs(coded[:, numeric]) < 1e-9, axis=1))) if numeric else 0
    summary = {}
    for key, label in (("name", "Study"), ("device", "Device"),
                       ("design", "Design type"), ("seed", "Random seed")):
        if meta.get(key) not in (None, ""):
            summary[label] = str(meta[key])
    summary["Runs"] = str(fit.n)
    summary["Blocks"] = str(max(len(getattr(fit, "block_names", []) or []), 1))
    summary["Centre points"] = str(centre)
    summary["Responses"] = ", ".join(response_label(f, units) for f in fits)
    for name, value in (meta.get("fixed") or {}).items():  # e.g. the preset and the grains fed
        summary[f"Fixed: {name}"] = str(value)
    design = mapping_table(summary, key="design_summary", title="Design")
    rows = []
    for j, f in enumerate(fit.factors):
        if f.categorical:
            rows.append({"factor": f.name, "unit": f.unit, "low": np.nan, "high": np.nan,
                         "levels": " | ".join(map(str, f.levels))})
            continue
        levels = np.unique(np.round(f.to_actual(coded[:, j]), 10))
        rows.append({"factor": f.name, "unit": f.unit, "low": f.low, "high": f.high,
                     "levels": ", ".join(f"{v:g}" for v in levels)})
    factors = frame_table(
        pd.DataFrame(rows), key="design_factors", title="Factors (low = coded -1, high = coded +1)",
        headers={"factor": "Factor", "unit": "Unit", "low": "Low (-1)", "high": "High (+1)",
                 "levels": "Levels in the runs"}, formatters={"low": fmt_general, "high": fmt_general})
    return [Heading("Design summary"), TableRow((design, factors)),
            Paragraph("The run table with every response is in the appendix at the end.")]


def run_table_blocks(fits: Sequence, data: pd.DataFrame | None) -> list[Block]:
    """The appendix: the run table, formatted as recorded."""
    runs = run_table(fits, data)
    # the coded columns are in the runs table the report was made from; on the page they
    # would only push the responses past a 1280 px screen's edge
    shown = runs[[c for c in runs.columns if not str(c).endswith("_coded")]]
    whole = {c for c in shown.columns if c in ("std_order", "run_order", "block", "seed", "run", "replicate")}
    return [Heading("Appendix: run table"),
            Paragraph("Actual factor values and responses; the coded columns are in the runs table "
                      "the report was made from."),
            TableBlock(frame_table(shown, key="runs", title="Runs (plan and responses)",
                                   formatters={c: (_whole if c in whole else fmt_general) for c in shown.columns}))]


def _whole(x) -> str:
    """Seeds and run numbers as integers (a seed of 1234567 is not 1.23457e+06)."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        return "" if x is None else str(x)
    return "" if not np.isfinite(v) else str(int(round(v)))


def run_table(fits: Sequence, data: pd.DataFrame | None) -> pd.DataFrame:
    """The plan columns and every response, one row per run."""
    if data is not None:
        return data.reset_index(drop=True)
    fit = fits[0]
    table = {"run_order": list(fit.run_labels)}
    for j, f in enumerate(fit.factors):
        table[f.name] = (list(np.asarray(f.levels, dtype=object)[fit.coded[:, j].astype(int)])
                         if f.categorical else f.to_actual(fit.coded[:, j]))
    for other in fits:
        table[other.response] = other.y_raw
    return pd.DataFrame(table)


# -- one response -------------------------------------------------------------------
def _frames_of_summary(analysis) -> list[tuple[str, pd.DataFrame]]:
    """The fit-summary tables of an ``doe.analysis.Analysis`` in Design-Expert's order:
    the one-row-per-order summary, then the FitSummary's three tables."""
    out = []
    summary = getattr(analysis, "fit_summary", None)
    if isinstance(summary, pd.DataFrame) and len(summary):
        out.append(("Fit summary", summary))
    fs = getattr(analysis, "fit_summary_tables", None)
    for attr, title in (("sequential", "Sequential model sum of squares"), ("lack_of_fit", "Lack of fit tests"),
                        ("model_stats", "Model summary statistics")):
        if isinstance(getattr(fs, attr, None), pd.DataFrame):
            out.append((title, getattr(fs, attr)))
    return out


_SUMMARY_HEADERS = {"aliased": "Aliased", "suggested": "Suggested", "sequential_p": "Sequential p-value",
                    "lack_of_fit_p": "Lack of Fit p-value", "adj_r2": "Adjusted R²", "pred_r2": "Predicted R²",
                    "r2": "R²", "std_dev": "Std. Dev.", "press": "PRESS"}


def summary_blocks(analysis, prefix: str) -> list[Block]:
    """Fit summary (sequential model SS, lack of fit per order, suggested model) and the
    terms removed by model reduction, when the Analysis carries them."""
    out: list[Block] = []
    frames = _frames_of_summary(analysis)
    if frames:
        out.append(Heading("Fit summary", 3))
        fs = getattr(analysis, "fit_summary_tables", None)
        if fs is not None and getattr(fs, "suggested", None):
            out.append(Paragraph(f"Suggested model: {fs.suggested} (the highest order whose terms are "
                                 f"significant at alpha = {fs.alpha:g}, not aliased, without significant "
                                 f"lack of fit). Model fitted: {getattr(analysis, 'model', '')}."))
        tables = [frame_table(frame, key=f"{prefix}_fit_summary_{n + 1}", title=title, headers=_SUMMARY_HEADERS)
                  for n, (title, frame) in enumerate(frames)]
        for pair in range(0, len(tables), 2):
            out.append(TableRow(tuple(tables[pair:pair + 2])))
    red = getattr(analysis, "reduction", None)
    if isinstance(red, pd.DataFrame) and len(red):
        alpha = getattr(analysis, "alpha_out", None)
        out.append(Heading("Model reduction", 3))
        out.append(Paragraph(
            f"Backward elimination by p-value (alpha out = {alpha:g}), keeping the model hierarchical: "
            + "; ".join(f"removed {t} (p = {fmt_p(p)})" for t, p in zip(red["term"], red["p"])) + "."))
        out.append(TableBlock(frame_table(red, key=f"{prefix}_reduction", title="Terms removed, in order")))
    return out


def _text_items(obj) -> list[str]:
    if obj is None:
        return []
    if isinstance(obj, str):
        return [obj]
    return [str(x) for x in obj]


def cooks_limit(n: int, p: int) -> float:
    """The median of F(p, n - p): Cook's (1977) yardstick of a strongly influential run."""
    return float(stats.f.ppf(0.5, p, n - p)) if n > p else float("nan")


_DIAG_HEADERS = {"run": "Run", "actual": "Actual", "predicted": "Predicted", "residual": "Residual",
                 "leverage": "Leverage", "studentized_internal": "Int. studentized",
                 "studentized_external": "Ext. studentized", "cooks_d": "Cook's D", "dffits": "DFFITS",
                 "outlier": "Outlier"}
# three decimals, as Design-Expert's diagnostics report
_DIAG_FORMATS = {c: (lambda v: fmt_fixed(v, 3)) for c in ("leverage", "studentized_internal",
                                                          "studentized_external", "cooks_d", "dffits")}


def diagnostics_blocks(analysis, prefix: str, label: str) -> list[Block]:
    """The per-run diagnostics table, outliers named, and the six diagnostic plots."""
    fit = fit_of(analysis)
    d = fit.diagnostics()
    n, p = fit.n, fit.X.shape[1]
    runs = list(fit.run_labels)
    ext = d["studentized_external"].to_numpy(dtype=float)
    pred = d["predicted"].to_numpy(dtype=float)
    actual = d["actual"].to_numpy(dtype=float)
    cooks = d["cooks_d"].to_numpy(dtype=float)
    limit = outlier_limit(n, n - p - 1)
    flagged = [r for r, o in zip(runs, d["outlier"]) if bool(o)]
    ro = np.asarray(runs, float) if all(isinstance(r, (int, float, np.number)) for r in runs) else np.arange(1, n + 1)
    out: list[Block] = [Heading("Diagnostics", 3),
           TableBlock(frame_table(d, key=f"{prefix}_diagnostics", title="Diagnostics per run",
                                  headers=_DIAG_HEADERS, formatters=_DIAG_FORMATS)),
           Notes((f"Outliers (|externally studentized residual| > {limit:.2f}, Bonferroni 5 %): "
                  + (", ".join(f"run {r}" for r in flagged) if flagged else "none") + ".",),
                 kind="warning" if flagged else "note")]
    figs = [
        F.normal_probability_plot(ext, runs, key=f"{prefix}_normal_plot", response_label=label, outliers=flagged),
        F.residuals_vs_predicted_plot(pred, ext, runs, key=f"{prefix}_resid_vs_pred", response_label=label,
                                      limit=limit, outliers=flagged),
        F.residuals_vs_run_plot(ro, ext, runs, key=f"{prefix}_resid_vs_run", limit=limit, outliers=flagged),
        F.predicted_vs_actual_plot(actual, pred, key=f"{prefix}_pred_vs_actual", response_label=label),
        F.cooks_distance_plot(ro, cooks, runs, key=f"{prefix}_cooks", limit=cooks_limit(n, p)),
    ]
    bc = box_cox_figure(analysis, prefix)
    if bc is not None:
        figs.insert(4, bc)
    out.append(FigureGrid(tuple(figs)))
    return out


def box_cox_figure(analysis, prefix: str):
    """Box-Cox plot of the analysis' own search (``Analysis.boxcox``); a bare RSMFit is
    searched with ``doe.transforms.boxcox_search`` over its design matrix. None when
    the response is not positive."""
    from doe.transforms import boxcox_search

    fit = fit_of(analysis)
    bc = getattr(analysis, "boxcox", None) if analysis is not fit else None
    if bc is None:
        y = np.asarray(fit.y_raw, float)
        if y.min() <= 0 or fit.df_resid <= 1:
            return None
        bc = boxcox_search(y, fit.X)
    tr = getattr(fit, "transform", None)
    kind = getattr(tr, "kind", "none")
    current = {"none": 1.0, "ln": 0.0, "log10": 0.0}.get(kind, getattr(tr, "lam", 1.0))
    if kind == "logit":
        current = float("nan")
    fig = F.box_cox_plot(np.asarray(bc.lambdas), np.asarray(bc.ln_sse), key=f"{prefix}_box_cox",
                         best=bc.lam_best, ci_low=bc.ci_low, ci_high=bc.ci_high, current=current)
    cap = (f"Best lambda {bc.lam_best:.2f}, {bc.level:.0%} CI [{bc.ci_low:.2f}, {bc.ci_high:.2f}]"
           f"{f', k = {bc.k:g}' if bc.k else ''}; recommended transform: {bc.recommended}.")
    return F.ReportFigure(fig.key, fig.title, fig.png, cap)


def model_blocks(fit, prefix: str, warned=()) -> list[Block]:
    """ANOVA, fit statistics, coefficients and the final equation (coded and actual)."""
    what = "partial (type III)" if getattr(fit, "ss_type", "partial") == "partial" else "sequential (type I)"
    tr = getattr(fit, "transform", None)
    tr_label = getattr(tr, "label", "none")
    out: list[Block] = [Heading("ANOVA", 3)]
    anova = anova_table(fit.anova(), key=f"{prefix}_anova",
                        title=f"ANOVA for {fit.response}, {what} sums of squares")
    out.append(TableRow((anova, fit_stats_table(fit.fit_stats(), key=f"{prefix}_fit_stats"))))
    lof_note = getattr(fit, "lack_of_fit_note", "")
    if lof_note and lof_note not in warned:
        out.append(Notes((lof_note,), kind="warning"))
    if tr_label != "none":
        out.append(Notes((f"The response was analysed as {tr_label}({fit.response}); sums of squares and "
                          "coefficients are in that scale, predictions in response units.",)))
    out.append(Heading("Coefficients", 3))
    coefs = fit.coefficients()
    out.append(TableBlock(coefficients_table(coefs, key=f"{prefix}_coefficients")))
    eq_coded = fit.equation_coded() if hasattr(fit, "equation_coded") else coefs.rename(columns={"coded": "coef"})
    eq_actual = fit.equation_actual()
    left = equation_lines(_scaled_name(fit, tr_label), eq_coded["term"], eq_coded["coef"], coded=True)
    right = equation_lines(_scaled_name(fit, tr_label), eq_actual["term"], eq_actual["coef"], coded=False)
    out.append(Heading("Final equation", 3))
    out.append(Preformatted(tuple(left), caption="In terms of coded factors"))
    out.append(Preformatted(tuple(right), caption="In terms of actual factors"))
    out.append(TableBlock(equation_table(eq_coded.rename(columns={"coef": "coded"}), eq_actual,
                                         key=f"{prefix}_equation", title="Equation coefficients")))
    return out


def _scaled_name(fit, tr_label: str) -> str:
    return str(fit.response) if tr_label == "none" else f"{tr_label}({fit.response})"


def graph_blocks(fit, prefix: str, label: str, reference: np.ndarray, reference_name: str) -> list[Block]:
    """Contours and 3-D surfaces for every factor pair, perturbation and effect plots."""
    numeric = G.numeric_factors(fit)
    if not numeric:
        return []
    coded = np.asarray(fit.coded, float)
    observed = np.asarray(fit.y_raw, float)
    out: list[Block] = [Heading("Model graphs", 3),
           Paragraph(f"Factors not on a graph are held at the {reference_name}; design points lying on "
                     "the plotted plane are marked (on the surfaces at their observed response).")]
    if len(fit.factors) != len(numeric):
        out.append(Notes(("Categorical factors are held at their first level in the model graphs.",)))
    if len(numeric) >= 2:
        out.append(FigureGrid(tuple(G.pair_graphs(fit, coded_runs=coded, observed=observed, reference=reference,
                                                  response_label=label, key_prefix=prefix))))
    out.append(FigureGrid((G.perturbation(fit, reference=reference, response_label=label,
                                          key=f"{prefix}_perturbation"),)
                          + tuple(G.effects(fit, coded_runs=coded, observed=observed, reference=reference,
                                            response_label=label, key_prefix=prefix))))
    return out


def analysis_blocks(analysis, *, units=None, reference=None, reference_name="design centre") -> list[Block]:
    """Everything the report says about one response."""
    fit = fit_of(analysis)
    prefix = safe_stem(fit.response)
    label = response_label(fit, units)
    k = len(fit.factors)
    ref = np.zeros(k) if reference is None else np.asarray(reference, float)
    out: list[Block] = [Heading(f"Response: {fit.response}")]
    warnings = _text_items(getattr(analysis, "warnings", None))
    if warnings:
        out.append(Notes(tuple(warnings), kind="warning"))
    # the chosen model's ANOVA first; the fit summary that chose it follows
    out += model_blocks(fit, prefix, warned=warnings)
    out += summary_blocks(analysis, prefix)
    out += diagnostics_blocks(analysis, prefix, label)
    out += graph_blocks(fit, prefix, label, ref, reference_name)
    return out
