"""Numerical optimisation of one or several responses by overall desirability.

Many starts (the design's own points inside the region, plus seeded random points), a
local optimiser from scipy (SLSQP, with the region's bounds, sphere and linear
constraints), then a ranked list of distinct solutions. Where the desirability is flat
at 0 the objective adds a small shortfall term so a start walks towards the acceptable
range. A response's physical bounds (a removal rate of 0 to 100 %) are constraints: a
setting whose predicted mean leaves them has D = 0, so it is never the optimum.

Where many settings meet every goal fully (D = 1, e.g. a maximised response above its
HIGH limit), they are ranked by robustness: a second pass maximises the lower 95 %
prediction bound of each maximised response (the upper bound of each minimised one,
importance-weighted, in units of HIGH - LOW) while every goal stays met, and ties go to
the setting deepest inside the region. The share of the region where every goal is met
(the overlay) is estimated from seeded random points and reported.

Every solution carries each response's prediction with its confidence and prediction
intervals and warnings: on the region's edge, outside the runs' box or convex hull
(extrapolation), a prediction beyond the response's physical bounds (a removal rate
above 100 %) or beyond the observed range.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog, minimize

from doe.errors import UserError
from doe.optimize.desirability import Goal, overall_desirability
from doe.optimize.models import interval_function, mean_function, predict_frame
from doe.optimize.region import Region

MET_TOL = 1e-6  # D within this of 1 counts as every goal met (SLSQP ends a hair short of a bound)


@dataclass(frozen=True)
class Solution:
    """One optimum: ``coded``/``actual`` factor settings, overall ``desirability``,
    per-response predictions with intervals and desirability, ``factor_desirability``
    for goals on factors, and ``warnings``."""

    rank: int
    desirability: float
    coded: dict
    actual: dict
    responses: dict
    factor_desirability: dict = field(default_factory=dict)
    warnings: tuple = ()
    robustness: float | None = None
    margin: float = 0.0

    def to_dict(self) -> dict:
        keys = ("pred", "ci_low", "ci_high", "pi_low", "pi_high", "desirability")
        return {"rank": self.rank, "desirability": float(self.desirability),
                "factors": {k: float(v) for k, v in self.actual.items()},
                "coded": {k: float(v) for k, v in self.coded.items()},
                "responses": {n: {k: float(r[k]) for k in keys} for n, r in self.responses.items()},
                "robustness": None if self.robustness is None else float(self.robustness),
                "margin": float(self.margin),
                "warnings": list(self.warnings)}


@dataclass(frozen=True)
class OptimizationResult:
    """Ranked distinct solutions and how they were found (``seed``, ``n_starts``)."""

    solutions: tuple
    goals: tuple
    factor_goals: tuple
    region: Region
    seed: int
    n_starts: int
    level: float
    models: dict = field(default_factory=dict)
    notes: tuple = ()
    goal_met_fraction: float = 0.0
    acceptable_fraction: float = 0.0
    n_goal_met: int = 0
    physical_bounds: dict = field(default_factory=dict)

    @property
    def best(self) -> Solution:
        return self.solutions[0]

    def to_dict(self) -> dict:
        return {"solutions": [s.to_dict() for s in self.solutions],
                "goals": [g.to_dict() for g in self.goals],
                "factor_goals": [g.to_dict() for g in self.factor_goals],
                "region": self.region.to_dict(), "seed": self.seed, "n_starts": self.n_starts,
                "level": self.level, "models": dict(self.models), "notes": list(self.notes),
                "goal_met_fraction": float(self.goal_met_fraction),
                "acceptable_fraction": float(self.acceptable_fraction), "n_goal_met": int(self.n_goal_met),
                "physical_bounds": {k: list(v) for k, v in self.physical_bounds.items()}}

    def to_frame(self):
        import pandas as pd

        rows = []
        for s in self.solutions:
            row = {"rank": s.rank, "desirability": s.desirability}
            row.update(s.actual)
            row.update({f"{k}_coded": v for k, v in s.coded.items()})
            for name, r in s.responses.items():
                for key, v in r.items():
                    row[name if key == "pred" else f"{name}_{key}"] = v
            row["warnings"] = "; ".join(s.warnings)
            rows.append(row)
        return pd.DataFrame(rows)


class _Objective:
    """Desirability of a coded point; kept apart so the search loop stays readable."""

    def __init__(self, models, goals, factor_goals, factors, physical=None, level=0.95):
        self.names = [g.name for g in goals]
        self.f = {g.name: mean_function(models[g.name]) for g in goals}
        self.band = {g.name: interval_function(models[g.name], level) for g in goals
                     if g.goal in ("max", "min")}
        self.physical = {n: b for n, b in (physical or {}).items() if n in self.f}
        self.goals = [g for g in goals if g.goal != "none"]
        index = {f.name: j for j, f in enumerate(factors)}
        self.fgoals = [(g, index[g.name], factors[index[g.name]]) for g in factor_goals if g.goal != "none"]
        self.importance = [g.importance for g in self.goals] + [g.importance for g, _, _ in self.fgoals]

    def parts(self, x, range_met: bool = False, capped: bool = True):
        """Predictions, overall D and shortfall at coded rows ``x``; ``range_met`` counts
        range goals as met (their d = 1), for a search that holds them as constraints."""
        x = np.atleast_2d(x)
        preds = {n: self.f[n](x) for n in self.names}

        def d_of(g, y):
            return np.ones(len(x)) if range_met and g.goal == "range" else g.desirability(y)

        d = [d_of(g, preds[g.name]) for g in self.goals]
        d += [d_of(g, f.to_actual(x[:, j])) for g, j, f in self.fgoals]
        short = sum((g.shortfall(preds[g.name]) for g in self.goals), np.zeros(len(x)))
        short += sum((g.shortfall(f.to_actual(x[:, j])) for g, j, f in self.fgoals), np.zeros(len(x)))
        D = overall_desirability(np.column_stack(d) if d else np.empty((len(x), 0)), self.importance)
        if not capped:
            return preds, D, short
        inside, excess = self.within_physical(preds)
        return preds, np.where(inside, D, 0.0), short + excess

    def within_physical(self, preds):
        """Rows whose predictions keep to the physical bounds, and how far the others leave them."""
        m = len(next(iter(preds.values())))
        ok, excess = np.ones(m, dtype=bool), np.zeros(m)
        for name, (lo, hi) in self.physical.items():
            p = preds[name]
            span = abs(hi - lo) if lo is not None and hi is not None else max(1.0, float(np.max(np.abs(p))))
            tol = 1e-9 * span
            if hi is not None:
                ok &= p <= hi + tol
                excess += np.maximum(p - hi, 0.0) / span
            if lo is not None:
                ok &= p >= lo - tol
                excess += np.maximum(lo - p, 0.0) / span
        return ok, excess

    def physical_constraints(self):
        cons = []
        for name, (lo, hi) in self.physical.items():
            f = self.f[name]
            if hi is not None:
                cons.append({"type": "ineq", "fun": lambda x, f=f, hi=hi: hi - f(x)[0]})
            if lo is not None:
                cons.append({"type": "ineq", "fun": lambda x, f=f, lo=lo: f(x)[0] - lo})
        return cons

    def robustness(self, x) -> np.ndarray:
        """Importance-weighted mean of how far the 95 % prediction bound of each max/min goal
        gets (lower bound for max, upper for min), in units of HIGH - LOW from LOW (max) or
        HIGH (min); factor goals count by their value. Ranks settings that all reach D = 1."""
        x = np.atleast_2d(x)
        num, den = np.zeros(len(x)), 0.0
        for g in self.goals:
            if g.goal in ("max", "min"):
                _, lo, hi = self.band[g.name](x)
                num += g.importance * g.progress(lo if g.goal == "max" else hi)
                den += g.importance
        for g, j, f in self.fgoals:
            if g.goal in ("max", "min"):
                num += g.importance * g.progress(f.to_actual(x[:, j]))
                den += g.importance
        return num / den if den else num

    def value(self, x) -> float:
        _, D, short = self.parts(x)
        return float(-D[0] + (1e-3 * short[0] if D[0] <= 0 else 0.0))

    @property
    def has_range(self) -> bool:
        return any(g.goal == "range" for g in self.goals) or any(g.goal == "range" for g, _, _ in self.fgoals)

    def range_constraints(self):
        """Range goals as smooth inequalities (LOW <= y <= HIGH) instead of a 0/1 step."""
        cons = []
        for g in self.goals:
            if g.goal == "range":
                f = self.f[g.name]
                cons.append({"type": "ineq", "fun": lambda x, g=g, f=f: f(x)[0] - g.low})
                cons.append({"type": "ineq", "fun": lambda x, g=g, f=f: g.high - f(x)[0]})
        for g, j, fac in self.fgoals:
            if g.goal == "range":
                cons.append({"type": "ineq", "fun": lambda x, g=g, j=j, fac=fac: fac.to_actual(x[j]) - g.low})
                cons.append({"type": "ineq", "fun": lambda x, g=g, j=j, fac=fac: g.high - fac.to_actual(x[j])})
        return cons

    def progress(self, x) -> np.ndarray:
        """Importance-weighted mean unclipped progress of the max/min goals (tie-break)."""
        x = np.atleast_2d(x)
        num, den = np.zeros(len(x)), 0.0
        for g in self.goals:
            if g.goal in ("max", "min"):
                num += g.importance * g.progress(self.f[g.name](x))
                den += g.importance
        for g, j, f in self.fgoals:
            if g.goal in ("max", "min"):
                num += g.importance * g.progress(f.to_actual(x[:, j]))
                den += g.importance
        return num / den if den else num

    def met_constraints(self):
        """Keep every goal fully met (d = 1) and the physical bounds, for the robustness pass."""
        cons = self.physical_constraints()
        for g in self.goals:
            f = self.f[g.name]
            if g.goal in ("max", "min"):
                cons.append({"type": "ineq", "fun": lambda x, g=g, f=f: g.progress(f(x))[0] - 1.0})
            elif g.goal == "range":
                cons.append({"type": "ineq", "fun": lambda x, g=g, f=f: f(x)[0] - g.low})
                cons.append({"type": "ineq", "fun": lambda x, g=g, f=f: g.high - f(x)[0]})
            elif g.goal == "target":
                cons.append({"type": "eq", "fun": lambda x, g=g, f=f: f(x)[0] - g.target})
        for g, j, fac in self.fgoals:
            if g.goal in ("max", "min"):
                cons.append({"type": "ineq", "fun": lambda x, g=g, j=j, fac=fac:
                             g.progress(fac.to_actual(x[j])) - 1.0})
            elif g.goal == "range":
                cons.append({"type": "ineq", "fun": lambda x, g=g, j=j, fac=fac: fac.to_actual(x[j]) - g.low})
                cons.append({"type": "ineq", "fun": lambda x, g=g, j=j, fac=fac: g.high - fac.to_actual(x[j])})
            elif g.goal == "target":
                cons.append({"type": "eq", "fun": lambda x, g=g, j=j, fac=fac: fac.to_actual(x[j]) - g.target})
        return cons


def in_convex_hull(points: np.ndarray, x: np.ndarray) -> bool:
    """Is ``x`` a convex combination of the rows of ``points``? (a small LP)"""
    P = np.atleast_2d(points)
    n = len(P)
    A_eq = np.vstack([P.T, np.ones((1, n))])
    b_eq = np.concatenate([x, [1.0]])
    res = linprog(np.zeros(n), A_eq=A_eq, b_eq=b_eq, bounds=[(0, None)] * n, method="highs")
    return res.status == 0


def _warnings(x, region: Region, factors, frames, goals, design_coded, physical, observed) -> list[str]:
    out = []
    edges = region.edges(x)
    if edges:
        out.append("on the edge of the region: " + ", ".join(edges))
    if design_coded is not None and len(design_coded):
        lo, hi = design_coded.min(axis=0), design_coded.max(axis=0)
        beyond = [f"{f.name}" for j, f in enumerate(factors) if x[j] < lo[j] - 1e-9 or x[j] > hi[j] + 1e-9]
        if beyond:
            out.append("outside the range of the data in " + ", ".join(beyond) + ": extrapolation")
        elif not in_convex_hull(design_coded, x):
            out.append("outside the convex hull of the runs (no run surrounds this point): "
                       "the prediction extrapolates; confirm it with runs")
    for g in goals:
        row = frames[g.name]
        pred = row["pred"]
        if physical and g.name in physical:
            plo, phi = physical[g.name]
            tol = 1e-6 * max(1.0, abs(phi - plo) if phi is not None and plo is not None else abs(pred))
            if phi is not None and pred > phi + tol:
                out.append(f"{g.name}: predicted {pred:.4g} is above its physical upper bound {phi:g}")
            if plo is not None and pred < plo - tol:
                out.append(f"{g.name}: predicted {pred:.4g} is below its physical lower bound {plo:g}")
        if observed and g.name in observed:
            olo, ohi = observed[g.name]
            tol = 1e-6 * max(1.0, abs(ohi - olo))
            if pred > ohi + tol:
                out.append(f"{g.name}: predicted {pred:.4g} exceeds the largest observed value {ohi:g}")
            elif pred < olo - tol:
                out.append(f"{g.name}: predicted {pred:.4g} is below the smallest observed value {olo:g}")
    return out


def _local(fun, x0, region: Region, constraints, maxiter=200, ftol=1e-10):
    """One SLSQP run inside the region; the start comes back if the end leaves it."""
    res = minimize(fun, x0, method="SLSQP", bounds=list(zip(region.lower, region.upper)),
                   constraints=constraints, options={"maxiter": maxiter, "ftol": ftol})
    x = np.clip(res.x, region.lower, region.upper)
    return x if region.contains(x, tol=1e-6)[0] else np.asarray(x0, dtype=float)


def _search(obj: _Objective, region: Region, starts, distinct_tol: float):
    """Local optima of D from every start, then the range-goal refinement; ``(points, D)``."""
    cons = region.scipy_constraints()
    value_cons = cons + obj.physical_constraints() if obj.physical else cons
    found = np.array([_local(obj.value, x0, region, value_cons) for x0 in starts])
    _, D, _ = obj.parts(found)
    if obj.has_range:
        # the 0/1 step of a range goal stalls a gradient search: hold it as constraints instead
        rcons = value_cons + obj.range_constraints()
        for i in np.flatnonzero(D > 0):
            x = _local(lambda z: -obj.parts(z, range_met=True)[1][0], found[i], region, rcons, ftol=1e-12)
            if obj.parts(x)[1][0] >= D[i]:
                found[i] = x
        _, D, _ = obj.parts(found)
    return found, D


def _pushable(obj: _Objective) -> bool:
    return any(g.goal in ("max", "min") for g in obj.goals) or \
        any(g.goal in ("max", "min") for g, _, _ in obj.fgoals)


def _robust_pass(obj: _Objective, region: Region, points: np.ndarray, distinct_tol: float,
                 limit: int = 6) -> np.ndarray:
    """From up to ``limit`` distinct D = 1 points, maximise the robustness while every goal stays met."""
    cons = region.scipy_constraints() + obj.met_constraints()
    out: list[np.ndarray] = []
    seen: list[np.ndarray] = []
    for x0 in points:
        if len(seen) >= limit or any(np.linalg.norm(x0 - y) <= distinct_tol for y in seen):
            continue
        seen.append(x0)
        x = _local(lambda z: -obj.robustness(z)[0], x0, region, cons, maxiter=300, ftol=1e-12)
        keep = obj.parts(x)[1][0] >= 1 - MET_TOL and obj.robustness(x)[0] >= obj.robustness(x0)[0]
        out.append(x if keep else x0)
    return np.array(out) if out else np.empty((0, region.k))


def margin_inside(region: Region, x: np.ndarray) -> np.ndarray:
    """Coded distance from each row of ``x`` to the nearest boundary of the region."""
    x = np.atleast_2d(x)
    m = np.minimum((x - region.lower).min(axis=1), (region.upper - x).min(axis=1))
    if region.radius is not None:
        m = np.minimum(m, region.radius - np.linalg.norm(x, axis=1))
    for a, b in region.constraints:
        norm = float(np.linalg.norm(a))
        if norm > 0:
            m = np.minimum(m, (b - x @ a) / norm)
    return m


def optimize(models: Mapping[str, object], goals: Sequence[Goal], region: Region,
             factor_goals: Sequence[Goal] = (), design_coded=None, n_random: int = 40, seed: int = 0,
             level: float = 0.95, physical_bounds: Mapping[str, tuple] | None = None,
             observed: Mapping[str, tuple] | None = None, max_solutions: int = 10,
             distinct_tol: float = 0.05, overlay_points: int = 4000) -> OptimizationResult:
    """Maximise the overall desirability of ``goals`` over ``region``.

    ``models``: ``{response: fitted model}`` (coded predictors, see
    :mod:`doe.optimize.models`); ``goals``: response goals with their limits set;
    ``factor_goals``: goals on factors (actual units; limits default to the region's);
    ``design_coded`` (n, k): the runs, used as starts and for the extrapolation check;
    ``n_random`` seeded random starts (``seed``); ``physical_bounds``:
    ``{response: (low, high)}`` (either may be ``None``): a setting whose predicted mean
    leaves them is infeasible; ``observed``: the observed range of each response.
    Solutions closer than ``distinct_tol`` (coded) merge. ``overlay_points`` seeded random
    points of the region estimate the share where the goals are met.
    """
    factors = region.factors
    goals = tuple(goals)
    if not goals:
        raise UserError("optimize: give at least one --response NAME:GOAL")
    for g in goals:
        if g.name not in models:
            raise UserError(f"--response {g.name}: no model for {g.name!r} (responses: {', '.join(models)})")
        if not g.complete:
            raise UserError(f"goal on {g.name}: limits not set")
    index = {f.name: j for j, f in enumerate(factors)}
    fgoals = []
    for g in factor_goals:
        if g.name not in index:
            raise UserError(f"--factor {g.spec()!r}: {g.name!r} is not a factor (factors: {', '.join(index)})")
        f = factors[index[g.name]]
        fgoals.append(g.with_default_limits(f.to_actual(region.lower[index[g.name]]),
                                            f.to_actual(region.upper[index[g.name]])))
    physical = {n: tuple(b) for n, b in (physical_bounds or {}).items()}
    obj = _Objective(models, goals, fgoals, factors, physical=physical, level=level)
    if not obj.goals and not obj.fgoals:
        raise UserError("optimize: every goal is 'none'; give at least one max, min, target or range goal")
    rng = np.random.default_rng(seed)
    design = None if design_coded is None else np.atleast_2d(np.asarray(design_coded, dtype=float))
    start_sets = []
    if design is not None:
        uniq = np.unique(np.round(design, 12), axis=0)
        start_sets.append(uniq[region.contains(uniq)])
    start_sets.append(region.sample(n_random, rng))
    starts = np.concatenate(start_sets)
    if not len(starts):
        raise UserError("optimize: found no start point inside the region; check --bound and --constraint")
    found, D = _search(obj, region, starts, distinct_tol)
    # the overlay: where in the region is every goal met (D = 1), where is any met (D > 0)
    cloud = region.sample(overlay_points, np.random.default_rng([seed, 1]))
    cloud_D = obj.parts(cloud)[1] if len(cloud) else np.empty(0)
    # the share the model predicts fully met, before the physical bounds cap it
    met_frac = float(np.mean(obj.parts(cloud, capped=False)[1] >= 1 - MET_TOL)) if len(cloud) else 0.0
    ok_frac = float(np.mean(cloud_D > 0)) if len(cloud) else 0.0
    met = D >= 1 - MET_TOL
    if _pushable(obj) and (met.any() or np.any(cloud_D >= 1 - MET_TOL)):
        # a few of the most robust D = 1 points start the robustness pass: the local optima found,
        # and random points in case those miss a lobe of the D = 1 set
        starts_met = found[met][np.argsort(-obj.robustness(found[met]))] if met.any() else found[met]
        extra = cloud[cloud_D >= 1 - MET_TOL]
        extra = extra[np.argsort(-obj.robustness(extra))[:3]] if len(extra) else extra
        robust = _robust_pass(obj, region, np.concatenate([starts_met, extra]), distinct_tol, limit=6)
        found = np.concatenate([found[~met], robust, starts_met])
        D = obj.parts(found)[1]
    met = D >= 1 - MET_TOL
    rob = obj.robustness(found) if _pushable(obj) else np.zeros(len(found))
    margin = margin_inside(region, found)
    # D first; among D = 1 robustness (to 0.1 % of HIGH - LOW, so near-equal ones tie), then depth
    # inside the region;
    # below D = 1 the unclipped progress breaks ties, as before
    tie = np.where(met, np.round(rob, 3), obj.progress(found))
    order = np.lexsort((-margin, -tie, -np.round(D, 10)))
    kept: list[int] = []
    for i in order:
        if all(np.linalg.norm(found[i] - found[j]) > distinct_tol for j in kept):
            kept.append(i)
        if len(kept) >= max_solutions:
            break
    distinct_met: list = []
    for i in order:
        if met[i] and all(np.linalg.norm(found[i] - found[j]) > distinct_tol for j in distinct_met):
            distinct_met.append(i)
    n_met = len(distinct_met)
    solutions = []
    for rank, i in enumerate(kept, start=1):
        x = found[i]
        frames = {g.name: predict_frame(models[g.name], x[None, :], level=level).iloc[0] for g in goals}
        responses = {}
        for g in goals:
            row = frames[g.name]
            responses[g.name] = {k: float(row[k]) for k in ("pred", "se_fit", "ci_low", "ci_high",
                                                              "pi_low", "pi_high")}
            responses[g.name]["desirability"] = float(g.desirability(row["pred"]))
        fdes = {g.name: float(g.desirability(fac.to_actual(x[j]))) for g, j, fac in obj.fgoals}
        warns = _warnings(x, region, factors, frames, goals, design, physical_bounds, observed)
        solutions.append(Solution(
            rank=rank, desirability=float(D[i]),
            coded={f.name: float(x[j]) for j, f in enumerate(factors)},
            actual={f.name: float(f.to_actual(x[j])) for j, f in enumerate(factors)},
            responses=responses, factor_desirability=fdes, warnings=tuple(warns),
            robustness=float(rob[i]) if met[i] and _pushable(obj) else None, margin=float(margin[i])))
    notes = []
    if solutions[0].desirability <= 0:
        bounds_note = " and the physical bounds" if physical else ""
        notes.append(f"no setting in the region meets every goal's limits{bounds_note} (overall "
                     "desirability 0): relax a limit or widen the region")
    if met.any():
        what = "; ".join(_robust_words(g) for g in obj.goals if g.goal in ("max", "min"))
        capped = " (before the physical bounds)" if physical else ""
        notes.append(f"the model predicts every goal fully met (desirability 1) on {100 * met_frac:.1f} % "
                     f"of the region{capped}; {n_met} distinct setting(s) with desirability 1 found, ranked by "
                     "robustness"
                     + (f" ({what})" if what else "") + ", then by distance inside the region")
    kinds = {g.name: type(models[g.name]).__name__ for g in goals}
    return OptimizationResult(solutions=tuple(solutions), goals=goals, factor_goals=tuple(fgoals),
                              region=region, seed=seed, n_starts=len(starts), level=level,
                              models=kinds, notes=tuple(notes), goal_met_fraction=met_frac,
                              acceptable_fraction=ok_frac, n_goal_met=int(n_met), physical_bounds=physical)


def _robust_words(g: Goal) -> str:
    return f"largest lower prediction bound of {g.name}" if g.goal == "max" else \
        f"smallest upper prediction bound of {g.name}"
