"""The report's first screen: the answer before the details.

One table a reader can stop at: the study and its design (with the fixed device
settings, which decide how coarse a simulated response is), per response the model with
R², Pred R² and the lack-of-fit test, the recommended setting with each response's
prediction and 95 % prediction interval, the warnings that matter, and the confirmation
result when there is one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from reports.render import Heading, Notes, Paragraph, TableBlock
from reports.tables import fmt_auto, fmt_fixed, fmt_p, mapping_table


def _lack_of_fit_p(fit):
    try:
        table = fit.anova()
    except (ValueError, KeyError, AttributeError):  # a fit without residual df has no ANOVA rows
        return None
    row = table[table["source"] == "Lack of Fit"]
    if row.empty or row["p"].isna().all():
        return None
    return float(row["p"].iloc[0])


def _model_line(analysis, fit) -> str:
    model = getattr(analysis, "model", None) or "model"
    stats = fit.fit_stats()
    parts = [f"{model} ({len(fit.term_names)} terms)", f"R² {fmt_fixed(stats.get('r2'), 4)}",
             f"Pred R² {fmt_fixed(stats.get('pred_r2'), 4)}"]
    p = _lack_of_fit_p(fit)
    if p is None:
        parts.append("lack of fit: not testable (no replicated runs)")
    else:
        parts.append(f"lack of fit p {fmt_p(p)} ({'significant' if p < 0.05 else 'not significant'})")
    return ", ".join(parts)


def _setting(solution, factors, units) -> str:
    bits = []
    for f in factors:
        if f.name in solution.actual:
            value = solution.actual[f.name]
            text = str(value) if f.categorical else fmt_auto(value)
            bits.append(f"{f.name} = {text}" + (f" {f.unit}" if f.unit else ""))
    return ", ".join(bits)


def _prediction(name, r, units) -> str:
    unit = units.get(name, "")
    unit = f" {unit}" if unit else ""
    return (f"{fmt_auto(r['pred'])}{unit} (95 % PI {fmt_auto(r['pi_low'])} to {fmt_auto(r['pi_high'])}; "
            f"d = {fmt_fixed(r.get('desirability'), 3)})")


def _confirmation_line(confirmation) -> list[str]:
    lines: list[str] = []
    if hasattr(confirmation, "columns") and {"response", "confirmation", "inside"} <= set(confirmation.columns):
        return _confirmation_frame_lines(confirmation)
    responses = confirmation.get("responses") if isinstance(confirmation, Mapping) else None
    if not isinstance(responses, Mapping):
        return lines
    for name, r in responses.items():
        runs = list(r.get("runs_inside_pi", []))
        inside = sum(bool(b) for b in runs)
        mean = r.get("mean")
        text = (f"{name}: {inside} of {len(runs)} runs inside their 95 % PI"
                + (f"; mean {fmt_auto(mean)}" if mean is not None else "")
                + (f" {'inside' if r.get('mean_inside') else 'OUTSIDE'} the PI of the mean"
                   f" ({fmt_auto(r.get('mean_pi_low'))} to {fmt_auto(r.get('mean_pi_high'))})"
                   if r.get("mean_pi_low") is not None else ""))
        lines.append(text)
    return lines


def _confirmation_frame_lines(frame) -> list[str]:
    """The same line from the study runner's table: one row per run, then the mean."""
    lines = []
    for name, rows in frame.groupby("response", sort=False):
        label = rows["confirmation"].astype(str)
        runs = rows[label.str.startswith("run")]
        mean = rows[label.str.startswith("mean")]
        text = f"{name}: {int((runs['inside'] == 'yes').sum())} of {len(runs)} runs inside their 95 % PI"
        if len(mean):
            m = mean.iloc[0]
            text += (f"; mean {fmt_auto(m['simulated'])} {'inside' if m['inside'] == 'yes' else 'OUTSIDE'} "
                     f"the PI of the mean ({fmt_auto(m['pi_low'])} to {fmt_auto(m['pi_high'])})")
        lines.append(text)
    return lines


def summary_blocks(analyses: Sequence, fits: Sequence, *, study_meta: Mapping | None = None,
                   units: Mapping[str, str] | None = None, optimization=None, confirmation=None) -> list:
    """The summary heading, its table and the warnings that matter."""
    meta = dict(study_meta or {})
    units = dict(units or {})
    fit = fits[0]
    items: dict = {}
    study = str(meta.get("name") or "")
    if meta.get("description"):
        study = f"{study}: {meta['description']}" if study else str(meta["description"])
    if study:
        items["Study"] = study
    design = str(meta.get("design") or "").strip()
    seed = meta.get("seed")
    items["Design"] = ", ".join(b for b in (design, f"{fit.n} runs", f"{len(fit.factors)} factors",
                                          f"random seed {int(seed)}" if seed is not None else "") if b)
    fixed = meta.get("fixed") or {}
    if meta.get("device"):
        items["Device"] = str(meta["device"]) + (
            " (" + ", ".join(f"{k} = {v}" for k, v in fixed.items()) + ")" if fixed else "")
    for a, f in zip(analyses, fits):
        items[f"Model of {f.response}"] = _model_line(a, f)
    warnings: list[str] = []
    best = None
    if optimization is not None and getattr(optimization, "solutions", None):
        best = optimization.solutions[0]
        items["Recommended setting"] = (_setting(best, fit.factors, units)
                                        + f" (overall desirability {fmt_fixed(best.desirability, 3)})")
        for name, r in best.responses.items():
            items[f"Predicted {name}"] = _prediction(name, r, units)
        warnings += list(best.warnings)
    elif optimization is None:
        items["Recommended setting"] = "no optimisation goal given (add --goal, or a goal in the study file)"
    if confirmation is not None:
        lines = _confirmation_line(confirmation)
        items["Confirmation"] = "; ".join(lines) if lines else "see the confirmation section"
    for a in analyses:
        warnings += [f"{fit_of(a).response}: {w}" for w in getattr(a, "warnings", ())
                     if "lack of fit" in w.lower() or "extrapolat" in w.lower()]
    out = [Heading("Summary"),
           TableBlock(mapping_table(items, key="summary", title="The answer first", headers=("", ""))),
           ]
    if warnings:
        out.append(Notes(tuple(dict.fromkeys(warnings)), kind="warning"))
    if best is not None:
        out.append(Paragraph("The prediction interval is for one new run at the recommended setting; "
                             "confirm it with runs there before quoting it."))
    return out


def fit_of(analysis):
    return getattr(analysis, "fit", analysis)
