"""Plain-text rendering of an analysis, as ``doe analyze`` prints it (Design-Expert's
order of sections). Used by the CLI and by the study pipeline's ``analysis_*.txt``.
"""

from __future__ import annotations

import math

import numpy as np


def _num(v, fmt="{:.4g}") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    return fmt.format(v)


def _p(v) -> str:
    if v is None or not math.isfinite(v):
        return ""
    return "< 0.0001" if v < 1e-4 else f"{v:.4f}"


def anova_text(anova) -> str:
    lines = [f"{'Source':<22}{'Sum of Squares':>16}{'df':>5}{'Mean Square':>14}{'F-value':>11}{'p-value':>11}"]
    for r in anova.to_dict(orient="records"):
        lines.append(f"{r['source']:<22}{_num(r['ss'], '{:.6g}'):>16}{r['df']:>5}{_num(r['ms'], '{:.6g}'):>14}"
                     f"{_num(r['f'], '{:.2f}'):>11}{_p(r['p']):>11}")
    return "\n".join(lines)


def analysis_text(result) -> str:
    """The readable report of ``doe analyze`` (Design-Expert's order of sections)."""
    fit = result.fit
    s = fit.fit_stats()
    reduced = ", reduced" if len(result.reduction) else ""
    lines = [f"Response {fit.response}: {fit.n} runs, model {result.model}{reduced} "
             f"({len(fit.terms)} terms, {fit.ss_type} sums of squares, transform {fit.transform.label})", ""]
    if len(result.fit_summary):
        lines.append("Fit summary")
        lines.append(f"{'Source':<12}{'Sequential p':>14}{'Lack-of-fit p':>15}{'Adj R^2':>10}{'Pred R^2':>10}")
        for r in result.fit_summary.to_dict(orient="records"):
            tag = " aliased" if r["aliased"] else (" suggested" if r["suggested"] else "")
            lines.append(f"{r['source']:<12}{_p(r['sequential_p']):>14}{_p(r['lack_of_fit_p']):>15}"
                         f"{_num(r['adj_r2'], '{:.4f}'):>10}{_num(r['pred_r2'], '{:.4f}'):>10}{tag}")
        lines.append("")
    if len(result.reduction):
        lines.append(f"Backward reduction (alpha out {result.alpha_out:g}): removed "
                     + ", ".join(f"{t} (p={p:.4f})" for t, p in result.reduction.itertuples(index=False)))
        lines.append("")
    lines += ["ANOVA", anova_text(fit.anova())]
    if fit.lack_of_fit_note:
        lines.append(f"note: {fit.lack_of_fit_note}")
    lines += ["", f"Std. Dev. {s['std_dev']:.4g}   Mean {s['mean']:.4g}   C.V. % {s['cv_percent']:.3g}",
              f"R^2 {s['r2']:.4f}   Adjusted R^2 {s['adj_r2']:.4f}   Predicted R^2 {s['pred_r2']:.4f}   "
              f"Adeq Precision {s['adeq_precision']:.4g}   PRESS {s['press']:.5g}", "",
              "Coefficients (coded units)",
              f"{'Term':<22}{'Estimate':>12}{'Std. Error':>12}{'95% CI low':>12}{'95% CI high':>12}{'VIF':>8}"]
    for r in fit.coefficients().to_dict(orient="records"):
        lines.append(f"{r['term']:<22}{r['coded']:>12.5g}{_num(r['se'], '{:.4g}'):>12}{_num(r['ci_low'], '{:.5g}'):>12}"
                     f"{_num(r['ci_high'], '{:.5g}'):>12}{_num(r['vif'], '{:.3g}'):>8}")
    lhs = fit.response if fit.transform.kind == "none" else f"{fit.transform.label}({fit.response})"
    lines += ["", "Equation in coded units", f"{lhs} = " + _equation(fit.equation_coded())]
    eq = fit.equation_actual()
    if len(eq):
        lines += ["", "Equation in actual units", f"{lhs} = " + _equation(eq, "{:+.6g}")]
    d = fit.diagnostics()
    lines += ["", "Diagnostics per run (Bonferroni outlier flag on the externally studentized residual)",
              f"{'Run':>5}{'Actual':>11}{'Predicted':>11}{'Residual':>10}{'Leverage':>10}"
              f"{'Int. stud.':>11}{'Ext. stud.':>11}{'Cook D':>9}{'DFFITS':>9}  Outlier"]
    lines += diagnostics_lines(d)
    if d["outlier"].any():
        lines += ["", "Outlier runs: " + ", ".join(str(r) for r in d.loc[d["outlier"], "run"])]
    if result.boxcox is not None:
        b = result.boxcox
        lines += ["", f"Box-Cox: best lambda {b.lam_best:.3g}, 95% CI ({b.ci_low:.3g}, {b.ci_high:.3g}); "
                      f"recommended transform: {b.recommended}"]
    check = getattr(result, "transform_check", None)
    if check is not None:
        lo, hi = check.bounds
        lines += ["", f"Bounded response (physical bounds {lo:g} to {hi:g}): PRESS on the original scale"]
        for r in check.table.to_dict(orient="records"):
            tag = "  better" if r["transform"] == check.better else ""
            note = f"  ({r['note']})" if r["note"] else ""
            lines.append(f"  {r['transform']:<22}PRESS {_num(r['press'], '{:.5g}'):>12}   "
                         f"Pred R^2 {_num(r['pred_r2'], '{:.4f}'):>8}{tag}{note}")
    if result.warnings:
        lines += ["", "Warnings"] + [f"- {w}" for w in result.warnings]
    return "\n".join(lines)


_DIAG_COLUMNS = ("actual", "predicted", "residual", "leverage", "studentized_internal",
                 "studentized_external", "cooks_d", "dffits")


def _diagnostics_row(run, stats, out) -> str:
    """One run's row: ``stats`` the 8 numbers of _DIAG_COLUMNS, ``out`` the outlier flag."""
    act, pred, res, lev, si, se, cd, df = stats
    return (f"{run!s:>5}{act:>11.4g}{pred:>11.4g}{res:>10.3f}{lev:>10.3f}{_num(si, '{:.3f}'):>11}"
            f"{_num(se, '{:.3f}'):>11}{_num(cd, '{:.3f}'):>9}{_num(df, '{:.3f}'):>9}  "
            f"{'yes' if out else ''}").rstrip()


def diagnostics_lines(d, chunk: int = 10000) -> list[str]:
    """The per-run diagnostics rows, as ``_diagnostics_row`` formats each.

    A chunk of rows goes through one %-format (a C loop: 0.2 s for 100 000 runs where a
    Python call per row took 2.3 s); only the rows with a non-finite statistic (leverage
    1), which print blanks, are formatted one by one.
    """
    values = np.column_stack([d[c].to_numpy(dtype=float) for c in _DIAG_COLUMNS])
    outlier = d["outlier"].to_numpy(dtype=bool)
    runs = d["run"].to_numpy(dtype=object)
    row = "%5s%11.4g%11.4g%10.3f%10.3f%11.3f%11.3f%9.3f%9.3f%s"
    lines: list[str] = []
    for s in range(0, len(d), chunk):
        m = min(len(d), s + chunk) - s
        table = np.empty((m, 10), dtype=object)
        table[:, 0] = runs[s:s + m]
        table[:, 1:9] = values[s:s + m].astype(object)
        table[:, 9] = np.where(outlier[s:s + m], "  yes", "")
        lines += ("\n".join([row] * m) % tuple(table.ravel())).split("\n")
    for i in np.flatnonzero(~np.isfinite(values[:, 4:]).all(axis=1)):
        lines[i] = _diagnostics_row(runs[i], values[i], outlier[i])
    return lines


def _equation(eq, fmt="{:+.5g}") -> str:
    parts = []
    for term, c in eq.itertuples(index=False):
        v = fmt.format(c)
        parts.append(v if term == "Intercept" else f"{v[0]} {v[1:]}*{term.replace(':', '*')}")
    return " ".join(parts).lstrip("+ ")
