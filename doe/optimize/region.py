"""The region an optimum may be sought in, in coded units.

* ``cube``: every coded factor within [-1, +1] (the factorial box), or the box of the
  data when its runs reach further (the axial points of a CCD);
* ``sphere``: ``|x| <= radius``, by default the axial radius of the design
  (the largest distance of an axial run, one with a single non-zero coded factor,
  whether it sits beyond the cube or on its faces at +-1; for designs without axial
  runs, such as a Box-Behnken, the largest distance of any run from the centre); the
  region says which (``radius_source``);
* explicit factor bounds in actual units (``NAME=LOW:HIGH``) narrow either;
* linear constraints in actual units, ``2*width + h_dist <= 300`` (parsed, never eval'd).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linprog

from doe.coding import Factor
from doe.errors import UserError

_TERM_RE = re.compile(r"\s*([+-]?)\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)?"
                      r"\s*\*?\s*([A-Za-z_][A-Za-z0-9_]*)?\s*")


@dataclass(frozen=True)
class LinearConstraint:
    """``sum coef[name] * actual[name] <= bound`` (actual units); ``text`` as given."""

    coef: tuple  # ((name, value), ...)
    bound: float
    text: str = ""

    def coded(self, factors: Sequence[Factor]) -> tuple[np.ndarray, float]:
        """The same constraint as ``a @ x_coded <= b``."""
        index = {f.name: j for j, f in enumerate(factors)}
        a = np.zeros(len(factors))
        b = self.bound
        for name, c in self.coef:
            if name not in index:
                raise UserError(f"constraint {self.text!r}: {name!r} is not a factor "
                                f"(factors: {', '.join(index)})")
            f = factors[index[name]]
            a[index[name]] += c * f.half_range
            b -= c * f.centre
        return a, b


def parse_constraint(text: str) -> LinearConstraint:
    """Parse ``2*width + h_dist <= 300`` or ``width - v_dist >= 10`` (actual units).

    >>> parse_constraint("2*width + h_dist <= 300").coef
    (('width', 2.0), ('h_dist', 1.0))
    """
    where = f"--constraint {text!r}"
    for op in ("<=", ">="):
        if op in text:
            lhs, _, rhs = text.partition(op)
            break
    else:
        raise UserError(f"{where}: expected an inequality with <= or >=, e.g. 2*width + h_dist <= 300")
    try:
        bound = float(rhs.strip())
    except ValueError:
        raise UserError(f"{where}: the right-hand side {rhs.strip()!r} must be a number") from None
    coef: dict[str, float] = {}
    pos, s = 0, lhs.strip()
    if not s:
        raise UserError(f"{where}: nothing left of {op}")
    while pos < len(s):
        m = _TERM_RE.match(s, pos)
        if not m or m.end() == pos or not m.group(3):
            raise UserError(f"{where}: cannot read {s[pos:]!r}; write terms as COEF*NAME joined by + or -")
        if pos > 0 and not m.group(1):
            raise UserError(f"{where}: terms must be joined by + or - near {s[pos:]!r}")
        sign = -1.0 if m.group(1) == "-" else 1.0
        c = float(m.group(2)) if m.group(2) else 1.0
        coef[m.group(3)] = coef.get(m.group(3), 0.0) + sign * c
        pos = m.end()
    bad = [str(v) for v in [bound, *coef.values()] if not math.isfinite(v)]
    if bad:
        raise UserError(f"{where}: every number must be finite ({bad[0]} is not; 1e999 overflows)")
    if op == ">=":
        coef = {k: -v for k, v in coef.items()}
        bound = -bound
    return LinearConstraint(coef=tuple(coef.items()), bound=bound, text=text.strip())


@dataclass(frozen=True)
class Region:
    """Where the optimiser may go, in coded units.

    ``lower``/``upper``: coded box (always present; for a sphere, the cube around it);
    ``radius``: sphere radius (coded) or ``None``; ``constraints``: coded ``(a, b)``
    pairs meaning ``a @ x <= b``; ``texts``: the constraints as the user wrote them.
    """

    factors: tuple
    kind: str
    lower: np.ndarray
    upper: np.ndarray
    radius: float | None = None
    constraints: tuple = field(default=())
    texts: tuple = field(default=())
    radius_source: str = ""

    def describe(self) -> str:
        """``cube``, or the sphere with its radius and where the radius came from."""
        if self.radius is None:
            return self.kind
        source = f"; {self.radius_source}" if self.radius_source else ""
        return f"sphere of radius {self.radius:.4g} (coded{source})"

    @property
    def k(self) -> int:
        return len(self.factors)

    def contains(self, x, tol: float = 1e-7) -> np.ndarray:
        """True for each coded row of ``x`` inside the region."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        ok = np.all((x >= self.lower - tol) & (x <= self.upper + tol), axis=1)
        if self.radius is not None:
            ok &= np.linalg.norm(x, axis=1) <= self.radius + tol
        for a, b in self.constraints:
            ok &= x @ a <= b + tol * max(1.0, abs(b))
        return ok

    def edges(self, x, tol: float = 1e-5) -> list[str]:
        """Human-readable list of the region boundaries the coded point ``x`` sits on."""
        x = np.asarray(x, dtype=float)
        out = []
        for j, f in enumerate(self.factors):
            unit = f" {f.unit}" if f.unit else ""
            if abs(x[j] - self.upper[j]) <= tol:
                out.append(f"{f.name} at its upper limit ({f.to_actual(self.upper[j]):.6g}{unit})")
            elif abs(x[j] - self.lower[j]) <= tol:
                out.append(f"{f.name} at its lower limit ({f.to_actual(self.lower[j]):.6g}{unit})")
        if self.radius is not None and abs(np.linalg.norm(x) - self.radius) <= tol:
            out.append(f"on the sphere of radius {self.radius:.4g} (coded)")
        for (a, b), text in zip(self.constraints, self.texts):
            if abs(a @ x - b) <= tol * max(1.0, abs(b)):
                out.append(f"on the constraint {text}")
        return out

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` seeded random points inside the region (rejection sampling)."""
        got: list[np.ndarray] = []
        tries = 0
        while sum(len(g) for g in got) < n and tries < 200:
            m = max(4 * n, 64)
            if self.radius is not None:
                d = rng.standard_normal((m, self.k))
                d /= np.linalg.norm(d, axis=1, keepdims=True)
                x = d * self.radius * rng.random((m, 1)) ** (1.0 / self.k)
            else:
                x = self.lower + (self.upper - self.lower) * rng.random((m, self.k))
            got.append(x[self.contains(x)])
            tries += 1
        pts = np.concatenate(got) if got else np.empty((0, self.k))
        return pts[:n]

    def scipy_constraints(self) -> list[dict]:
        """Inequality constraints (``fun(x) >= 0``) for scipy's SLSQP."""
        cons = []
        if self.radius is not None:
            r2 = self.radius ** 2
            cons.append({"type": "ineq", "fun": lambda x: r2 - x @ x, "jac": lambda x: -2.0 * x})
        for a, b in self.constraints:
            cons.append({"type": "ineq", "fun": (lambda x, a=a, b=b: b - a @ x),
                         "jac": (lambda x, a=a: -a)})
        return cons

    def check_feasible(self) -> None:
        """Raise a UserError when no point satisfies the bounds and constraints together."""
        if not self.constraints:
            if self.radius is not None:
                nearest = np.clip(0.0, self.lower, self.upper)
                if np.linalg.norm(nearest) > self.radius + 1e-12:
                    raise UserError("the region is empty: the factor bounds lie outside the sphere "
                                    f"of radius {self.radius:.4g}; widen the bounds or use --region cube")
            return
        A = np.array([a for a, _ in self.constraints])
        b = np.array([b for _, b in self.constraints])
        res = linprog(np.zeros(self.k), A_ub=A, b_ub=b, bounds=list(zip(self.lower, self.upper)),
                      method="highs")
        if res.status != 0:
            raise UserError("the region is empty: no factor setting within the bounds meets "
                            f"{' and '.join(self.texts)}; relax a constraint or widen a bound")
        if self.radius is not None:
            # nearest feasible point to the centre: a small QP, done with SLSQP
            from scipy.optimize import minimize

            r = minimize(lambda x: x @ x, res.x, jac=lambda x: 2 * x, method="SLSQP",
                         bounds=list(zip(self.lower, self.upper)),
                         constraints=[{"type": "ineq", "fun": (lambda x, a=a, bb=bb: bb - a @ x)}
                                      for a, bb in self.constraints])
            if np.sqrt(r.fun) > self.radius + 1e-6:
                raise UserError("the region is empty: the constraints "
                                f"{' and '.join(self.texts)} leave nothing inside the sphere of "
                                f"radius {self.radius:.4g}; relax a constraint or use --region cube")

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "coded_lower": [float(v) for v in self.lower],
            "coded_upper": [float(v) for v in self.upper],
            "actual_lower": {f.name: float(f.to_actual(self.lower[j])) for j, f in enumerate(self.factors)},
            "actual_upper": {f.name: float(f.to_actual(self.upper[j])) for j, f in enumerate(self.factors)},
            "radius": self.radius,
            "radius_source": self.radius_source,
            "constraints": list(self.texts),
        }


def design_radius(coded_runs) -> tuple[float, str]:
    """The design's radius and which it is: the largest distance of an axial run (one
    non-zero coded factor, at +-1 or beyond) when the design has axial runs, else the
    largest distance of any run from the centre."""
    x = np.atleast_2d(np.asarray(coded_runs, dtype=float))
    nonzero = np.sum(np.abs(x) > 1e-9, axis=1)
    axial = x[nonzero == 1]
    if axial.size and x.shape[1] > 1:
        return float(np.max(np.abs(axial))), "the design's axial radius"
    return float(np.max(np.linalg.norm(x, axis=1))), "the largest distance of a run from the centre"


def axial_radius(coded_runs) -> float:
    """The radius of :func:`design_radius`."""
    return design_radius(coded_runs)[0]


def make_region(factors: Sequence[Factor], kind: str = "cube", coded_runs=None,
                bounds: dict | None = None, constraints: Sequence[str | LinearConstraint] = (),
                radius: float | None = None) -> Region:
    """Build a region.

    ``coded_runs`` (n, k): the design, used for the cube's reach and the sphere's radius.
    ``bounds``: ``{name: (low, high)}`` in actual units, narrowing the region.
    ``constraints``: text (see :func:`parse_constraint`) or parsed constraints.
    """
    factors = tuple(factors)
    k = len(factors)
    cat = [f.name for f in factors if f.categorical]
    if cat:
        raise UserError(f"optimisation over the categorical factor {cat[0]} is not supported: "
                        "analyse one level at a time (filter the runs table by that level)")
    if kind not in ("cube", "sphere"):
        raise UserError(f"--region {kind!r}: use cube or sphere")
    lower, upper = -np.ones(k), np.ones(k)
    if coded_runs is not None:
        x = np.atleast_2d(np.asarray(coded_runs, dtype=float))
        lower = np.minimum(lower, x.min(axis=0))
        upper = np.maximum(upper, x.max(axis=0))
    rad, source = None, ""
    if kind == "sphere":
        if radius is not None:
            rad, source = float(radius), "given with --radius"
        elif coded_runs is not None:
            rad, source = design_radius(coded_runs)
        else:
            rad, source = float(np.sqrt(k)), "the cube's corners (no runs given)"
        if not rad > 0:
            raise UserError(f"--radius {rad:g}: the sphere radius must be positive")
        lower, upper = np.maximum(lower, -rad), np.minimum(upper, rad)
    index = {f.name: j for j, f in enumerate(factors)}
    for name, (lo, hi) in (bounds or {}).items():
        if name not in index:
            raise UserError(f"--bound {name}: {name!r} is not a factor (factors: {', '.join(index)})")
        if not lo < hi:
            raise UserError(f"--bound {name}={lo:g}:{hi:g}: low must be below high")
        f = factors[index[name]]
        lower[index[name]] = max(lower[index[name]], float(f.to_coded(lo)))
        upper[index[name]] = min(upper[index[name]], float(f.to_coded(hi)))
        if lower[index[name]] > upper[index[name]]:
            raise UserError(f"--bound {name}={lo:g}:{hi:g} lies outside the region "
                            f"({f.to_actual(-1):g} to {f.to_actual(1):g}); the region is empty")
    parsed = [parse_constraint(c) if isinstance(c, str) else c for c in constraints]
    coded = tuple(c.coded(factors) for c in parsed)
    region = Region(factors=factors, kind=kind, lower=lower, upper=upper, radius=rad,
                    constraints=coded, texts=tuple(c.text for c in parsed), radius_source=source)
    region.check_feasible()
    return region
