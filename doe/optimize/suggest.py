"""Sequential design: propose the next runs.

* ``ei``: where the expected improvement of the overall desirability under GP models of
  the responses is largest. EI at x is ``E[max(D(Y(x)) - D_best, 0)]`` with ``Y``
  independent Gaussians from each response's GP (latent mean and s.d.), estimated by
  Monte Carlo with common, seeded random numbers; ``D_best`` is the best desirability
  of the runs already made. A batch of N is built greedily, each chosen point added to
  the GPs at its predicted mean ("kriging believer", Ginsbourger et al. 2010) so the
  next pick goes elsewhere.
* ``axial``: the 2k axial points (+-alpha on each axis) and centre points that turn a
  two-level factorial into a central composite design, as a new block.

The plan CSV has the project's plan columns (``std_order, run_order, block,
point_type``, each factor's actual value and ``<name>_coded``), so ``doe analyze`` can
take it stacked under the old runs once its responses are filled in.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from doe.coding import coded_name
from doe.errors import UserError
from doe.files import write_atomic
from doe.optimize.desirability import Goal, overall_desirability

if TYPE_CHECKING:  # annotations only: importing the GP module costs scipy at run time
    from doe.optimize.gp import GPSurrogate


@dataclass(frozen=True)
class Suggestion:
    """Proposed runs: ``coded`` (N, k), ``point_type`` per run, ``block``,
    ``criterion`` per run (EI of desirability for ``ei``; NaN for ``axial``), ``seed``."""

    factors: tuple
    method: str
    coded: np.ndarray
    point_type: tuple
    block: int
    criterion: np.ndarray
    seed: int
    best_observed: float | None = None
    notes: tuple = ()

    def to_frame(self, first_std_order: int = 1) -> pd.DataFrame:
        n = len(self.coded)
        order = np.random.default_rng(self.seed).permutation(n) + first_std_order
        df = pd.DataFrame({"std_order": np.arange(first_std_order, first_std_order + n),
                           "run_order": order, "block": self.block, "point_type": list(self.point_type)})
        for j, f in enumerate(self.factors):
            df[f.name] = f.to_actual(self.coded[:, j])
        for j, f in enumerate(self.factors):
            df[coded_name(f.name)] = self.coded[:, j]
        if self.method == "ei":
            df["expected_improvement"] = self.criterion
        return df

    def to_dict(self) -> dict:
        return {"method": self.method, "seed": self.seed, "block": self.block,
                "best_observed_desirability": self.best_observed,
                "runs": self.to_frame().to_dict(orient="records"), "notes": list(self.notes)}


def _desirability(goals, ys: Mapping[str, np.ndarray]) -> np.ndarray:
    active = [g for g in goals if g.goal != "none"]
    d = np.column_stack([g.desirability(ys[g.name]) for g in active])
    return overall_desirability(d, [g.importance for g in active])


def expected_improvement(gps: Mapping[str, GPSurrogate], goals: Sequence[Goal], coded, best: float,
                         n_mc: int = 256, seed: int = 0) -> np.ndarray:
    """Monte Carlo EI of the overall desirability at coded points (common random numbers)."""
    x = np.atleast_2d(coded)
    rng = np.random.default_rng(seed)
    active = [g for g in goals if g.goal != "none"]
    z = rng.standard_normal((len(active), n_mc))
    draws = {}
    for i, g in enumerate(active):
        fr = gps[g.name].predict(x)
        draws[g.name] = fr["pred"].to_numpy()[:, None] + fr["se_fit"].to_numpy()[:, None] * z[i][None, :]
    m = x.shape[0]
    D = _desirability(active, {k: v.ravel() for k, v in draws.items()}).reshape(m, n_mc)
    return np.maximum(D - best, 0.0).mean(axis=1)


def suggest_ei(gps: Mapping[str, GPSurrogate], goals: Sequence[Goal], region, observed: Mapping[str, np.ndarray],
               n_runs: int, seed: int = 0, n_candidates: int = 1000, n_mc: int = 256,
               block: int = 2) -> Suggestion:
    """The next ``n_runs`` by greedy expected improvement of desirability.

    ``gps``: {response: GPSurrogate}; ``observed``: {response: (n,) values of the runs made}.
    """
    if n_runs < 1:
        raise UserError(f"--runs {n_runs}: propose at least 1 run")
    active = [g for g in goals if g.goal != "none"]
    if not active:
        raise UserError("suggest: give at least one --response goal other than none")
    rng = np.random.default_rng(seed)
    cand = region.sample(n_candidates, rng)
    notes: list[str] = []
    active = [_open_limits(g, gps[g.name], cand, np.asarray(observed[g.name], float), notes) for g in active]
    best = float(np.max(_desirability(active, {g.name: np.asarray(observed[g.name], float) for g in active})))
    gps = dict(gps)
    chosen, crit = [], []
    for i in range(n_runs):
        ei = expected_improvement(gps, active, cand, best, n_mc=n_mc, seed=seed + 1 + i)
        j = int(np.argmax(ei))
        x = cand[j]
        chosen.append(x)
        crit.append(float(ei[j]))
        for g in active:
            gp = gps[g.name]
            gps[g.name] = gp.with_point(x, float(gp.predict(x[None, :])["pred"].iloc[0]))
        cand = np.delete(cand, j, axis=0)
    if max(crit) <= 1e-12:
        if best >= 1 - 1e-9:
            notes.append("the expected improvement is nil everywhere: the best run already has desirability 1 "
                         "under these limits, so no run can improve on it; widen a goal's limit beyond the "
                         "best run (e.g. NAME:max:LOW:HIGH with HIGH above it) or make confirmation runs")
        else:
            notes.append("the expected improvement is nil everywhere: the GP sees no setting likely to beat "
                         "the best run; the runs proposed are the least bad, consider confirmation runs instead")
    return Suggestion(factors=region.factors, method="ei", coded=np.array(chosen),
                      point_type=("suggested",) * n_runs, block=block, criterion=np.array(crit),
                      seed=seed, best_observed=best, notes=tuple(notes))


def _open_limits(goal: Goal, gp: GPSurrogate, candidates, observed: np.ndarray, notes: list[str]) -> Goal:
    """A max (min) goal whose upper (lower) limit the best run already reaches, opened up.

    With Design-Expert's default limits (the observed range) the best run of a ``max``
    goal scores d = 1 and no run can improve on it, so EI is nil everywhere. For EI the
    limit is moved out to the GP's largest upper (smallest lower) 95 % bound over the
    region, the best a run there may plausibly give, and a note says so.
    """
    lo, hi = float(np.min(observed)), float(np.max(observed))
    if goal.goal == "max" and goal.high is not None and goal.high <= hi:
        pred, se = _pred_se(gp, candidates)
        reach = float(np.max(pred + 1.96 * se))
        if reach <= goal.high:
            return goal
        notes.append(f"{goal.name}: the best run ({hi:.4g}) already reaches the upper limit {goal.high:.4g}; "
                     f"for the expected improvement the limit is {reach:.4g}, the GP's largest 95 % upper "
                     "bound over the region")
        return replace(goal, high=reach)
    if goal.goal == "min" and goal.low is not None and goal.low >= lo:
        pred, se = _pred_se(gp, candidates)
        reach = float(np.min(pred - 1.96 * se))
        if reach >= goal.low:
            return goal
        notes.append(f"{goal.name}: the best run ({lo:.4g}) already reaches the lower limit {goal.low:.4g}; "
                     f"for the expected improvement the limit is {reach:.4g}, the GP's smallest 95 % lower "
                     "bound over the region")
        return replace(goal, low=reach)
    return goal


def _pred_se(gp: GPSurrogate, candidates) -> tuple[np.ndarray, np.ndarray]:
    fr = gp.predict(np.atleast_2d(candidates))
    return fr["pred"].to_numpy(), fr["se_fit"].to_numpy()


def axial_block(design_coded, factors, alpha="rotatable", n_center: int = 2, seed: int = 0,
                block: int = 2) -> Suggestion:
    """Axial points at +-alpha and ``n_center`` centre points completing a factorial to a CCD.

    ``alpha``: ``rotatable`` (F^(1/4), F the factorial points), ``orthogonal``, ``blocked``,
    ``spherical``, ``face`` or a number (see doe.designs.composite.alpha_value).
    """
    from doe.designs.composite import alpha_value

    x = np.atleast_2d(np.asarray(design_coded, dtype=float))
    k = x.shape[1]
    centre = np.all(np.abs(x) < 1e-9, axis=1)
    corner = np.all(np.abs(np.abs(x) - 1) < 1e-9, axis=1)
    if not np.all(centre | corner):
        i = int(np.flatnonzero(~(centre | corner))[0])
        raise UserError(f"suggest --axial: run {i + 1} is neither a factorial corner (+-1) nor a centre "
                        "point; the axial block completes a two-level factorial only (use --method ei)")
    if not corner.any():
        raise UserError("suggest --axial: the data have no factorial points")
    f = int(len(np.unique(x[corner], axis=0)))
    n0f = int(centre.sum())
    n_total = len(x) + 2 * k + n_center
    a = alpha_value(alpha, k, f, n_total, n0f, n_center)
    pts = []
    for j in range(k):
        for s in (-1.0, 1.0):
            p = np.zeros(k)
            p[j] = s * a
            pts.append(p)
    pts += [np.zeros(k)] * int(n_center)
    types = ("axial",) * (2 * k) + ("center",) * int(n_center)
    return Suggestion(factors=tuple(factors), method="axial", coded=np.array(pts), point_type=types,
                      block=block, criterion=np.full(len(pts), np.nan), seed=seed,
                      notes=(f"alpha = {a:.4g} ({alpha}); F = {f} factorial points",))


def write_plan(path: str, frame: pd.DataFrame) -> None:
    """Write a plan CSV atomically (temp file in the same folder, then rename)."""
    write_atomic(path, frame.to_csv(index=False), what="--out")
