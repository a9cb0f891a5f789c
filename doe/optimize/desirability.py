"""Derringer-Suich desirability functions and the overall desirability.

Individual desirabilities (Derringer & Suich 1980, J. Quality Technology 12:214-219):

* ``max``:  0 below LOW, ``((y - LOW) / (HIGH - LOW)) ** weight`` between, 1 above HIGH;
* ``min``:  1 below LOW, ``((HIGH - y) / (HIGH - LOW)) ** weight`` between, 0 above HIGH;
* ``target`` LOW:TARGET:HIGH: rises to 1 at TARGET and falls back to 0 at HIGH,
  each side with the same ``weight`` exponent, 0 outside [LOW, HIGH];
* ``range``: 1 inside [LOW, HIGH], 0 outside;
* ``none``:  always 1 and left out of the overall desirability.

Overall desirability, as Design-Expert combines goals with an importance ``r_i`` (1-5):
``D = (prod d_i ** r_i) ** (1 / sum r_i)``, the weighted geometric mean; any ``d_i = 0``
makes ``D = 0``. With all importances equal this is the plain geometric mean.

Spec text (CLI): ``NAME:GOAL[:LOW:HIGH]``, ``NAME:target:LOW:TARGET:HIGH``, then
optional ``:weight=W`` (0.1 to 10) and ``:importance=I`` (1 to 5).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from doe.coding import check_name
from doe.errors import UserError

GOALS = ("max", "min", "target", "range", "none")


def _num(text: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise UserError(f"{where}: {text!r} is not a number") from None
    if not np.isfinite(v):
        raise UserError(f"{where}: {text!r} is not a finite number")
    return v


@dataclass(frozen=True)
class Goal:
    """The goal on one response (or factor): ``goal`` in max/min/target/range/none.

    ``low``/``high`` are the limits in the response's own units (``None`` until filled
    from the data's observed range by :meth:`with_default_limits`); ``target`` only for
    ``target``. ``weight`` is the Derringer-Suich exponent (0.1-10, 1 = linear) and
    ``importance`` the Design-Expert importance (1-5, 3 = default).
    """

    name: str
    goal: str = "max"
    low: float | None = None
    high: float | None = None
    target: float | None = None
    weight: float = 1.0
    importance: int = 3

    def __post_init__(self):
        check_name(self.name, "response")
        where = f"goal on {self.name}"
        if self.goal not in GOALS:
            raise UserError(f"{where}: unknown goal {self.goal!r}; use one of {', '.join(GOALS)}")
        if not (0.1 <= self.weight <= 10):
            raise UserError(f"{where}: weight {self.weight:g} is outside 0.1..10")
        if self.importance not in (1, 2, 3, 4, 5):
            raise UserError(f"{where}: importance {self.importance!r} must be a whole number 1 to 5")
        if self.goal == "target" and (self.target is None or self.low is None or self.high is None):
            raise UserError(f"{where}: a target goal needs LOW:TARGET:HIGH, e.g. {self.name}:target:55:57.5:60")
        if self.goal == "range" and (self.low is None or self.high is None):
            raise UserError(f"{where}: a range goal needs LOW:HIGH, e.g. {self.name}:range:55:60")
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise UserError(f"{where}: LOW ({self.low:g}) must be below HIGH ({self.high:g})")
        if self.goal == "target":
            lo, t, hi = self._target_limits()
            if not (lo < t < hi):
                raise UserError(f"{where}: target {t:g} is outside its limits "
                                f"({lo:g}, {hi:g}); give LOW < TARGET < HIGH")

    def _limits(self) -> tuple[float, float]:
        """(LOW, HIGH), or a clear error while they are still to be filled from the data."""
        if self.low is None or self.high is None:
            raise UserError(f"goal on {self.name}: limits not set")
        return self.low, self.high

    def _target_limits(self) -> tuple[float, float, float]:
        lo, hi = self._limits()
        if self.target is None:
            raise UserError(f"goal on {self.name}: a target goal needs LOW:TARGET:HIGH")
        return lo, self.target, hi

    @property
    def complete(self) -> bool:
        return self.goal == "none" or (self.low is not None and self.high is not None)

    def with_default_limits(self, observed_low: float, observed_high: float) -> Goal:
        """Fill missing limits with the observed range (Design-Expert's default)."""
        if self.complete:
            return self
        lo = self.low if self.low is not None else float(observed_low)
        hi = self.high if self.high is not None else float(observed_high)
        if not lo < hi:
            raise UserError(f"goal on {self.name}: the observed range [{lo:g}, {hi:g}] is empty; "
                            f"give LOW:HIGH explicitly")
        return replace(self, low=lo, high=hi)

    # -- the desirability ---------------------------------------------------------
    def desirability(self, y) -> np.ndarray:
        """Individual desirability in [0, 1] of the values ``y`` (response units)."""
        y = np.asarray(y, dtype=float)
        if self.goal == "none":
            return np.ones_like(y)
        lo, hi = self._limits()
        s = self.weight
        if self.goal == "max":
            return np.clip((y - lo) / (hi - lo), 0.0, 1.0) ** s
        if self.goal == "min":
            return np.clip((hi - y) / (hi - lo), 0.0, 1.0) ** s
        if self.goal == "range":
            return ((y >= lo) & (y <= hi)).astype(float)
        t = self._target_limits()[1]
        up = np.clip((y - lo) / (t - lo), 0.0, 1.0) ** s
        down = np.clip((hi - y) / (hi - t), 0.0, 1.0) ** s
        return np.where(y <= t, up, down)

    def shortfall(self, y) -> np.ndarray:
        """How far (in units of HIGH - LOW) ``y`` lies where the desirability is 0.

        Zero wherever ``d > 0``; it lets an optimiser started in a flat ``d = 0`` region
        walk towards the acceptable range instead of stalling.
        """
        y = np.asarray(y, dtype=float)
        if self.goal == "none":
            return np.zeros_like(y)
        lo, hi = self._limits()
        span = hi - lo
        below = np.maximum(lo - y, 0.0) / span
        above = np.maximum(y - hi, 0.0) / span
        if self.goal == "max":
            return below
        if self.goal == "min":
            return above
        return below + above

    def progress(self, y) -> np.ndarray:
        """Unclipped progress of a max/min goal, for breaking ties between ``d = 1`` points."""
        y = np.asarray(y, dtype=float)
        if self.goal not in ("max", "min"):
            return np.zeros_like(y)
        lo, hi = self._limits()
        if self.goal == "max":
            return (y - lo) / (hi - lo)
        return (hi - y) / (hi - lo)

    def feasible(self, y) -> np.ndarray:
        """True where ``y`` meets the goal's limits (for the overlay plot)."""
        y = np.asarray(y, dtype=float)
        if self.goal == "none":
            return np.ones(y.shape, dtype=bool)
        lo, hi = self._limits()
        if self.goal == "max":
            return y >= lo
        if self.goal == "min":
            return y <= hi
        return (y >= lo) & (y <= hi)

    def spec(self) -> str:
        """The spec text this goal was (or could be) given as."""
        parts = [self.name, self.goal]
        if self.goal == "target":
            parts += [f"{self.low:g}", f"{self.target:g}", f"{self.high:g}"]
        elif self.goal != "none" and self.complete:
            parts += [f"{self.low:g}", f"{self.high:g}"]
        if self.weight != 1.0:
            parts.append(f"weight={self.weight:g}")
        if self.importance != 3:
            parts.append(f"importance={self.importance}")
        return ":".join(parts)

    def to_dict(self) -> dict:
        return {"name": self.name, "goal": self.goal, "low": self.low, "high": self.high,
                "target": self.target, "weight": self.weight, "importance": self.importance}


def parse_goal(spec: str, what: str = "--response") -> Goal:
    """Parse ``NAME:GOAL[:LOW:HIGH]`` / ``NAME:target:LOW:TARGET:HIGH`` [``:weight=W:importance=I``].

    >>> parse_goal("activity:target:55:57.5:60").target
    57.5
    >>> parse_goal("loss:min:0:5:importance=5").importance
    5
    """
    where = f"{what} {spec!r}"
    pieces = [p.strip() for p in str(spec).split(":")]
    if len(pieces) < 2 or not pieces[0]:
        raise UserError(f"{where}: expected NAME:GOAL[:LOW:HIGH], e.g. removal_rate:max or loss:min:0:5")
    name, goal = pieces[0], pieces[1].lower()
    check_name(name, "response" if what == "--response" else "factor")
    options, numbers = {}, []
    for p in pieces[2:]:
        if "=" in p:
            key, _, val = p.partition("=")
            key = key.strip().lower()
            if key not in ("weight", "importance"):
                raise UserError(f"{where}: unknown option {key!r}; use weight=W or importance=I")
            options[key] = val.strip()
        else:
            if options:
                raise UserError(f"{where}: limits must come before weight=/importance=")
            numbers.append(_num(p, where))
    if goal not in GOALS:
        raise UserError(f"{where}: unknown goal {goal!r}; use one of {', '.join(GOALS)}")
    low = high = target = None
    if goal == "target":
        if len(numbers) != 3:
            raise UserError(f"{where}: a target goal needs LOW:TARGET:HIGH, e.g. {name}:target:55:57.5:60")
        low, target, high = numbers
    elif goal == "none":
        if numbers:
            raise UserError(f"{where}: goal none takes no limits")
    else:
        if len(numbers) not in (0, 2):
            raise UserError(f"{where}: expected LOW:HIGH after the goal (two numbers), got {len(numbers)}")
        if numbers:
            low, high = numbers
    weight = _num(options["weight"], where) if "weight" in options else 1.0
    importance = 3
    if "importance" in options:
        imp = _num(options["importance"], where)
        if imp != int(imp):
            raise UserError(f"{where}: importance {options['importance']!r} must be a whole number 1 to 5")
        importance = int(imp)
    return Goal(name=name, goal=goal, low=low, high=high, target=target, weight=weight,
                importance=importance)


def overall_desirability(d: np.ndarray, importances: Sequence[int]) -> np.ndarray:
    """Weighted geometric mean of individual desirabilities.

    ``d`` is (m, g) (one column per goal, ``none`` goals already removed);
    ``D = exp(sum r_i ln d_i / sum r_i)``, 0 where any ``d_i`` is 0.
    """
    d = np.atleast_2d(np.asarray(d, dtype=float))
    r = np.asarray(importances, dtype=float)
    if d.shape[1] == 0:
        return np.ones(d.shape[0])
    with np.errstate(divide="ignore"):
        logs = np.log(np.clip(d, 0.0, 1.0))
    out = np.exp((logs * r).sum(axis=1) / r.sum())
    return np.where((d <= 0).any(axis=1), 0.0, out)
