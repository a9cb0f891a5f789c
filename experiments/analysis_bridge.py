"""The calls from a finished study into the toolkit's analysis, optimiser and reports.

Kept apart from the pipeline so that the one place which knows those packages'
entry points is small: ``doe.analysis.analyze`` (or ``doe.fit.fit_model``),
``doe.optimize.optimize_fits`` and ``reports``; ``StudyOptimum`` is the study's headline.
Each function raises ImportError when the stage is
not available in this install; the pipeline then notes it and goes on.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from experiments.study import Study

if TYPE_CHECKING:  # annotations only: the stages are imported when a study reaches them
    from doe.optimize.search import OptimizationResult


def analyze(study: Study, results: pd.DataFrame, response: str):
    """Fit the study's model to one response (as ``doe analyze`` does); a response with
    physical ``bounds`` also gets the logit-between-the-bounds check."""
    try:
        from doe.analysis import analyze as analyze_response
    except ImportError:
        pass
    else:
        bounds = next((r.bounds for r in study.responses if r.name == response), None)
        return analyze_response(results, response, study.doe_factors, model=study.model, block=study.block,
                                reduce=study.reduce, alpha_out=study.alpha_out, transform=study.transform,
                                bounds=bounds)
    from doe.fit import fit_model

    if study.model == "auto" or study.reduce:
        raise ImportError("model = auto and reduce need doe.analysis, which this install lacks")
    return fit_model(results, response, study.doe_factors, model=study.model, block=study.block,
                     transform=study.transform)


def _fit_of(analysis):
    """The fitted model (RSMFit) inside an analysis result."""
    for attr in ("fit", "final", "model_fit"):
        inner = getattr(analysis, attr, None)
        if inner is not None and hasattr(inner, "predict"):
            return inner
    return analysis


def analysis_dict(analysis) -> dict:
    return analysis.to_dict()


def analysis_text(analysis) -> str:
    """The text ``doe analyze`` prints, for ``analysis_<response>.txt``."""
    from doe.text import analysis_text as render

    return render(analysis) + "\n"


@dataclass(frozen=True)
class StudyOptimum:
    """The study's headline: the robust, feasible optimum with its intervals.

    ``result``: the full ``doe.optimize.OptimizationResult`` (ranked solutions); the
    headline is its first solution, which keeps every prediction inside the responses'
    physical bounds and, where many settings meet every goal, is the most robust one
    (largest lower 95 % prediction bound for a maximum). ``units``: response units for
    the text. ``to_dict()`` is ``optimum.json`` (``doe confirm`` runs at its ``factors``);
    ``lines()`` the last lines ``doe run`` prints; the report's optimisation section
    shows the same solution.
    """

    result: OptimizationResult
    seed: int
    units: dict = field(default_factory=dict)

    @property
    def best(self):
        return self.result.solutions[0]

    def to_dict(self) -> dict:
        out = self.result.to_dict()
        best = out["solutions"][0]
        return {"factors": best["factors"], "coded": best["coded"],
                "desirability": best["desirability"], "responses": best["responses"],
                "robustness": best.get("robustness"), "margin": best.get("margin"),
                "goal_met_fraction": out["goal_met_fraction"], "n_goal_met": out["n_goal_met"],
                "physical_bounds": out["physical_bounds"], "headline": self.lines(),
                "warnings": best["warnings"] + out.get("notes", []), "solutions": out["solutions"],
                "seed": self.seed}

    def lines(self) -> list[str]:
        """The headline as a few lines of text: where to run, what to expect, how sure."""
        best, res = self.best, self.result
        kind = "robust optimum" if best.robustness is not None else "optimum"
        factors = ", ".join(f"{f.name} {best.actual[f.name]:.4g}{(' ' + f.unit) if f.unit else ''}"
                            for f in res.region.factors)
        out = [f"{kind} (desirability {best.desirability:.3f}): {factors}"]
        pct = int(round(100 * res.level))
        for name, r in best.responses.items():
            unit = self.units.get(name, "")
            unit = f" {unit}" if unit else ""
            lo, hi = r["pi_low"], r["pi_high"]
            bounds = res.physical_bounds.get(name)
            capped = ""
            if bounds is not None:
                blo, bhi = bounds
                if bhi is not None and hi > bhi:
                    hi, capped = bhi, f" (the model's upper end {r['pi_high']:.4g} capped at the physical bound)"
                if blo is not None and lo < blo:
                    lo, capped = blo, f" (the model's lower end {r['pi_low']:.4g} capped at the physical bound)"
            out.append(f"  {name}: predicted {r['pred']:.4g}{unit}, {pct} % prediction interval "
                       f"{lo:.4g} to {hi:.4g}{unit}{capped}")
        if res.n_goal_met > 1:
            out.append(f"  {res.n_goal_met} distinct settings meet every goal; the model predicts the goals met "
                       f"on {100 * res.goal_met_fraction:.1f} % of the design region; this one has the "
                       "best worst case (prediction bound), then the most room inside the region")
        out.append("  confirm it: doe confirm runs the device at this setting with new seeds")
        return out


def optimize(study: Study, results: pd.DataFrame, analyses: Mapping[str, object]):
    """The desirability search with the study's goals: ``(OptimizationResult, optimum)``.

    As ``doe optimize`` (``doe.optimize.optimize_fits``): the coded cube reaching the
    design's points, missing goal limits filled from the observed range, the responses'
    physical bounds as constraints, the design points and seeded random points (the
    study's seed) as starts. ``optimum`` is ``StudyOptimum.to_dict()`` (optimum.json).
    """
    opt = study_optimum(study, results, analyses)
    return opt.result, opt.to_dict()


def study_optimum(study: Study, results: pd.DataFrame, analyses: Mapping[str, object]) -> StudyOptimum:
    """The study's headline optimum (see ``StudyOptimum``)."""
    try:
        from doe.optimize import Goal, optimize_fits
    except ImportError as exc:
        raise ImportError(f"doe.optimize is not available ({exc})") from None
    from doe.fit import code_data

    observed = {r.name: (float(results[r.name].min()), float(results[r.name].max()))
                for r in study.responses}
    goals = [Goal(r.name, r.goal, r.low, r.high, r.target, r.weight, r.importance) for r in study.responses]
    design = code_data(results, study.doe_factors)
    models = {name: _fit_of(a) for name, a in analyses.items()}
    physical = {r.name: r.bounds for r in study.responses if r.bounds is not None}
    result = optimize_fits(models, goals, region="cube", design_coded=design, observed=observed,
                           physical=physical, seed=study.seed)
    units = {r.name: getattr(r, "unit", "") for r in study.responses}
    return StudyOptimum(result, study.seed, units)


def report(study: Study, results: pd.DataFrame, analyses: Mapping[str, object], outdir: Path, *,
           optimization=None, confirmation=None, run_times=None, device_picture=None) -> Path:
    """The study's report in ``outdir/report/`` (HTML, Markdown, PNG, CSV); the HTML path."""
    try:
        from reports import render_report
    except ImportError as exc:
        raise ImportError(f"reports.render_report is not available ({exc})") from None
    title = study.description or f"Study {study.name}"
    paths = render_report(list(analyses.values()), out_dir=Path(outdir) / "report", title=title,
                          study_meta=study.to_dict(), data=results, optimization=optimization,
                          confirmation=confirmation, run_times=run_times,
                          device_picture=device_picture)
    return Path(paths.html)
