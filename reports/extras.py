"""Report sections beyond one response: optimisation, confirmation runs, simulation.

The optimisation section reads ``doe.optimize.search.OptimizationResult`` (ranked
``Solution`` objects with per-response predictions and intervals, the ``Goal``
objects); ramps are drawn with each goal's own ``Goal.desirability`` and the overlay
plot with ``Goal.feasible``, so the pictures show exactly what the optimiser used.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

import reports.figures as F
import reports.model_graphs as G
from reports.render import Block, FigureGrid, Heading, Notes, Paragraph, TableBlock
from reports.tables import fmt_auto, frame_table

MAX_OVERLAYS = 6   # pairs shown in the overlay section (all pairs of four factors)


def best_solution_coded(optimization, factors) -> np.ndarray | None:
    sols = getattr(optimization, "solutions", None) if optimization is not None else None
    if not sols:
        return None
    best = sols[0]
    return np.array([float(best.coded.get(f.name, 0.0)) for f in factors])


def solutions_frame(optimization, factors) -> pd.DataFrame:
    """One row per ranked solution: factors in actual units, each response's prediction
    with its 95 % CI and PI and desirability, the overall desirability, warnings."""
    rows = []
    for s in optimization.solutions:
        row = {"rank": s.rank}
        for f in factors:
            row[f.name] = s.actual.get(f.name, np.nan)
        for name, r in s.responses.items():
            row[name] = r.get("pred", np.nan)
            for key in ("ci_low", "ci_high", "pi_low", "pi_high", "desirability"):
                if key in r:
                    row[f"{name} {key}"] = r[key]
        row["desirability"] = s.desirability
        rows.append(row)
    return pd.DataFrame(rows)


def _interval(lo, hi) -> str:
    return f"{fmt_auto(lo)} to {fmt_auto(hi)}"


def _solutions_display(sols: pd.DataFrame, optimization, factors) -> pd.DataFrame:
    """The solutions with each interval in one cell, so the table fits a page."""
    show = pd.DataFrame({"Rank": sols["rank"]})
    for f in factors:
        show[f.label] = sols[f.name]
    names = list(optimization.solutions[0].responses)
    for name in names:
        show[name] = sols[name]
        if f"{name} ci_low" in sols:
            show[f"{name} 95% CI"] = [_interval(a, b) for a, b in zip(sols[f"{name} ci_low"], sols[f"{name} ci_high"])]
        if f"{name} pi_low" in sols:
            show[f"{name} 95% PI"] = [_interval(a, b) for a, b in zip(sols[f"{name} pi_low"], sols[f"{name} pi_high"])]
        if f"{name} desirability" in sols:
            show[f"d({name})"] = sols[f"{name} desirability"].map(lambda v: f"{float(v):.3f}")
    show["Desirability"] = sols["desirability"]
    return show


def _grouped_warnings(solutions) -> list[str]:
    """Each distinct warning once, with the solutions it applies to."""
    ranks: dict[str, list[int]] = {}
    for s in solutions:
        for w in s.warnings:
            ranks.setdefault(str(w), []).append(int(s.rank))
    out = []
    for w, rs in ranks.items():
        which = f"solution {rs[0]}" if len(rs) == 1 else (
            "all solutions" if len(rs) == len(solutions) else "solutions " + ", ".join(map(str, rs)))
        out.append(f"{which[0].upper()}{which[1:]}: {w}")
    return out


def _ramp(goal, value=None, x_label=None) -> dict:
    if goal.goal == "none":
        return {}
    lo, hi = float(goal.low), float(goal.high)
    pad = 0.15 * (hi - lo)
    x = np.linspace(lo - pad, hi + pad, 301)
    if goal.goal == "target":
        text = f"target {goal.target:g} in {lo:g} to {hi:g}"
    else:
        text = {"max": "maximise", "min": "minimise", "range": "in range"}[goal.goal] + f" {lo:g} to {hi:g}"
    if goal.weight != 1:
        text += f", weight {goal.weight:g}"
    return {"label": goal.name, "x_label": x_label or goal.name, "x": x, "d": np.asarray(goal.desirability(x), float),
            "value": value, "goal": text}


def optimization_blocks(optimization, fits: Sequence, *, units=None) -> list[Block]:
    """Ranked solutions, desirability ramps, the overlay plot of the feasible region
    and every warning the optimiser attached."""
    factors = list(fits[0].factors)
    out: list[Block] = [Heading("Optimisation")]
    goals = list(getattr(optimization, "goals", ()))
    fgoals = list(getattr(optimization, "factor_goals", ()))
    if goals or fgoals:
        out.append(Paragraph("Goals: " + "; ".join(g.spec() for g in goals + fgoals) + "."))
    if not optimization.solutions:
        out.append(Notes(("No solution was found.",), kind="warning"))
        return out
    meta = []
    for key, label in (("seed", "seed"), ("n_starts", "starts")):
        if getattr(optimization, key, None) is not None:
            meta.append(f"{label} {getattr(optimization, key)}")
    region = getattr(optimization, "region", None)
    if region is not None and getattr(region, "kind", None):
        meta.append(f"region {region.kind}")
    if meta:
        out.append(Paragraph("Search: " + ", ".join(meta) + "."))
    sols = solutions_frame(optimization, factors)
    out.append(TableBlock(frame_table(_solutions_display(sols, optimization, factors), raw=sols,
                                      key="optimization_solutions",
                                      title="Ranked solutions (actual units; 95 % CI and PI); warnings below",
                                      formatters={"Desirability": lambda v: f"{float(v):.3f}"})))
    warn = _grouped_warnings(optimization.solutions)
    warn += [str(n) for n in getattr(optimization, "notes", ())]
    if warn:
        out.append(Notes(tuple(warn), kind="warning"))
    best = optimization.solutions[0]
    units = units or {}
    flabel = {f.name: f.label for f in factors}
    ramps = [_ramp(g, value=best.responses.get(g.name, {}).get("pred"),
                   x_label=f"{g.name} [{units[g.name]}]" if units.get(g.name) else g.name) for g in goals]
    ramps += [_ramp(g, value=best.actual.get(g.name), x_label=flabel.get(g.name)) for g in fgoals]
    ramps = [r for r in ramps if r]
    figs = []
    if ramps:
        figs.append(F.desirability_ramps_plot(ramps, key="desirability_ramps"))
    models = dict(getattr(optimization, "models", {}) or {})
    models = {n: m for n, m in models.items() if hasattr(m, "predict")} or {f.response: f for f in fits}
    active = [g for g in goals if g.name in models and g.goal != "none"]
    numeric = [j for j, f in enumerate(factors) if not f.categorical]
    coded_best = best_solution_coded(optimization, factors)
    region = getattr(optimization, "region", None)
    if active and region is not None and coded_best is not None and len(numeric) >= 2:
        for i, j in list(itertools.combinations(numeric, 2))[:MAX_OVERLAYS]:
            figs.append(G.overlay(models, active, region=region, reference=coded_best, pair=(i, j),
                                  solution=coded_best, key=f"overlay_{factors[i].name}_{factors[j].name}"))
    if figs:
        out.append(Paragraph("Overlay plots hold the other factors at the best solution."))
        out.append(FigureGrid(tuple(figs)))
    return out


def _frame(obj) -> pd.DataFrame:
    if isinstance(obj, pd.DataFrame):
        return obj
    if hasattr(obj, "to_frame"):
        return obj.to_frame()
    if isinstance(obj, Mapping):
        if all(np.ndim(v) == 0 for v in obj.values()):
            return pd.DataFrame({"run": list(obj.keys()), "value": list(obj.values())})
        return pd.DataFrame(dict(obj))
    return pd.DataFrame(list(obj))


def confirmation_blocks(confirmation) -> list[Block]:
    """Confirmation runs (``doe confirm``'s ``confirm.json``): each response's runs and
    their mean against the 95 % prediction intervals at the optimum."""
    out: list[Block] = [Heading("Confirmation runs")]
    if isinstance(confirmation, Mapping) and isinstance(confirmation.get("responses"), Mapping):
        if confirmation.get("factors"):
            out.append(Paragraph("At " + ", ".join(f"{k} = {float(v):.4g}"
                                                   for k, v in confirmation["factors"].items())
                                 + (f"; seeds {', '.join(map(str, confirmation['seeds']))}"
                                    if confirmation.get("seeds") else "") + "."))
        rows = []
        for name, r in confirmation["responses"].items():
            rows.append({"response": name, "predicted": r.get("pred"), "pi_low": r.get("pi_low"),
                         "pi_high": r.get("pi_high"), "n": r.get("n"),
                         "observed": ", ".join(f"{float(v):.4g}" for v in r.get("runs", [])),
                         "runs_inside_pi": sum(bool(b) for b in r.get("runs_inside_pi", [])),
                         "mean": r.get("mean"), "mean_pi_low": r.get("mean_pi_low"),
                         "mean_pi_high": r.get("mean_pi_high"),
                         "mean_inside": "yes" if r.get("mean_inside") else "no"})
        out.append(TableBlock(frame_table(
            pd.DataFrame(rows), key="confirmation", title="Confirmation: observed vs. predicted (95 % PI)",
            headers={"response": "Response", "predicted": "Predicted", "n": "Runs", "observed": "Observed",
                     "runs_inside_pi": "Runs inside PI", "mean": "Mean", "mean_pi_low": "PI of mean, low",
                     "mean_pi_high": "PI of mean, high", "mean_inside": "Mean inside"})))
        outside = [r["response"] for r in rows if r["mean_inside"] == "no"]
        if outside:
            out.append(Notes((f"The confirmation mean falls outside its prediction interval for "
                              f"{', '.join(outside)}: the model does not hold at the optimum.",), kind="warning"))
        if confirmation.get("failed"):
            out.append(Notes((f"{confirmation['failed']} confirmation runs failed.",), kind="warning"))
        return out
    out.append(TableBlock(frame_table(_frame(confirmation), key="confirmation",
                                      title="Confirmation: observed vs. predicted (95 % PI)")))
    return out


def _picture_bytes(picture) -> bytes:
    if isinstance(picture, (bytes, bytearray)):
        data = bytes(picture)
    else:
        from doe.errors import UserError

        path = Path(picture)
        if not path.is_file():
            raise UserError(f"report: device picture {path} not found; run the study first or leave it out")
        data = path.read_bytes()
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        from doe.errors import UserError

        raise UserError("report: the device picture is not a PNG image")
    return data


def simulation_blocks(device_picture=None, run_times=None, device_caption: str = "") -> list[Block]:
    """A picture of the device for one run, and the wall time per run (plot and table)."""
    out: list[Block] = [Heading("Simulation")]
    figs = []
    if device_picture is not None:
        png = _picture_bytes(device_picture)
        figs.append(F.ReportFigure("device", "Device, one run", png,
                                   device_caption or "Particles coloured by species."))
    table = None
    if run_times is not None:
        df = _frame(run_times)
        if "value" in df.columns and "seconds" not in df.columns:
            df = df.rename(columns={"value": "seconds"})
        if "seconds" in df.columns and len(df):
            s = pd.to_numeric(df["seconds"], errors="coerce")
            out.append(Paragraph(f"{len(df)} runs: total {s.sum():.3g} s, mean {s.mean():.3g} s, "
                                 f"longest {s.max():.3g} s."))
            if "run" in df.columns:
                figs.append(F.run_times_plot(df["run"], s, key="run_times"))
        table = frame_table(df, key="run_times", title="Run time per run",
                            headers={"seconds": "Wall time [s]", "run": "Run"})
    if figs:
        out.append(FigureGrid(tuple(figs)))
    if table is not None:
        out.append(TableBlock(table))
    return out
