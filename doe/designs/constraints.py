"""Linear constraints on factors, in actual units: ``width + 2*air_speed <= 100``.

Parsed by a small tokenizer (numbers, factor names, + - *, one of <= >= < >), never
by eval. Each constraint becomes ``a . coded <= b`` over the coded factors.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from doe.errors import UserError

_TOKEN = re.compile(r"\s*(?:(?P<num>\d+(?:\.\d*)?(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?)"
                    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)|(?P<op><=|>=|<|>|[-+*]))")


@dataclass(frozen=True)
class LinearConstraint:
    """``coef . coded <= bound`` (coded units), kept with the text it came from."""

    text: str
    coef: tuple
    bound: float

    def satisfied(self, coded: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        return np.atleast_2d(coded) @ np.asarray(self.coef) <= self.bound + tol

    def to_dict(self) -> dict:
        return {"text": self.text, "coef_coded": list(self.coef), "bound_coded": self.bound}


def _linear(tokens, text, names):
    """Tokens of one side -> (coefficients per factor, constant)."""
    coef = dict.fromkeys(names, 0.0)
    const, i, n = 0.0, 0, len(tokens)
    if not tokens:
        raise UserError(f"constraint {text!r}: one side is empty")
    while i < n:
        sign = 1.0
        while i < n and tokens[i] in ("+", "-"):
            sign *= -1.0 if tokens[i] == "-" else 1.0
            i += 1
        if i >= n:
            raise UserError(f"constraint {text!r}: ends with an operator")
        factor, name = sign, None
        while True:
            tok = tokens[i]
            if isinstance(tok, float):
                factor *= tok
            elif tok in coef:
                if name is not None:
                    raise UserError(f"constraint {text!r}: {name}*{tok} is not linear")
                name = tok
            elif re.fullmatch(r"[A-Za-z_]\w*", str(tok)):
                raise UserError(f"constraint {text!r}: {tok!r} is not a factor (factors: {', '.join(names)})")
            else:
                raise UserError(f"constraint {text!r}: unexpected {tok!r}")
            i += 1
            if i < n and tokens[i] == "*":
                i += 1
                if i >= n:
                    raise UserError(f"constraint {text!r}: ends with '*'")
                continue
            break
        if name is None:
            const += factor
        else:
            coef[name] += factor
        if i < n and tokens[i] not in ("+", "-"):
            raise UserError(f"constraint {text!r}: expected + or - before {tokens[i]!r}")
    return coef, const


def parse_constraint(text: str, factors: Sequence) -> LinearConstraint:
    """Parse one constraint against numeric factors (``doe.coding.Factor``)."""
    names = [f.name for f in factors]
    tokens: list[float | str] = []
    pos = 0
    text = str(text)
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            if text[pos:].strip() == "":
                break
            raise UserError(f"constraint {text!r}: cannot read {text[pos:].strip()!r}")
        pos = m.end()
        if m.group("num") is not None:
            tokens.append(float(m.group("num")))
        else:
            tokens.append(m.group("name") or m.group("op"))
    ops = [t for t in tokens if isinstance(t, str) and t in ("<=", ">=", "<", ">")]
    if len(ops) != 1:
        raise UserError(f"constraint {text!r}: needs exactly one of <=, >=, <, >")
    k = tokens.index(ops[0])
    left, c_left = _linear(tokens[:k], text, names)
    right, c_right = _linear(tokens[k + 1:], text, names)
    # sum a_j x_j + c <= 0 in actual units
    a = np.array([left[n] - right[n] for n in names])
    c = c_left - c_right
    if ops[0] in (">=", ">"):
        a, c = -a, -c
    if not (np.all(np.isfinite(a)) and np.isfinite(c)):
        raise UserError(f"constraint {text!r}: every number must be finite (1e999 overflows)")
    if not np.any(a):
        raise UserError(f"constraint {text!r}: names no factor")
    for f, aj in zip(factors, a):
        if aj and f.categorical:
            raise UserError(f"constraint {text!r}: factor {f.name} is categorical")
    centre = np.array([0.0 if f.categorical else f.centre for f in factors])
    half = np.array([1.0 if f.categorical else f.half_range for f in factors])
    return LinearConstraint(text, tuple(float(v) for v in a * half), float(-(c + a @ centre)))


def parse_constraints(texts, factors) -> list[LinearConstraint]:
    if texts is None:
        return []
    if isinstance(texts, str):
        texts = [t for t in texts.split(";") if t.strip()]
    return [parse_constraint(t, factors) for t in texts]


def feasible(coded: np.ndarray, constraints: Sequence[LinearConstraint]) -> np.ndarray:
    ok = np.ones(np.atleast_2d(coded).shape[0], dtype=bool)
    for c in constraints:
        ok &= c.satisfied(coded)
    return ok


def vertices(constraints: Sequence[LinearConstraint], k: int, limit: int = 20_000) -> np.ndarray:
    """Vertices of the region -1 <= x <= 1, constraints satisfied (coded units).

    Every choice of k active bounds/constraints is solved and kept when feasible: the
    extreme points a D-optimal design of a constrained region needs as candidates.
    """
    a = np.array([np.eye(k)[j] for j in range(k)] + [-np.eye(k)[j] for j in range(k)]
                 + [np.asarray(c.coef) for c in constraints])
    b = np.array([1.0] * (2 * k) + [c.bound for c in constraints])
    if math.comb(len(a), k) > limit:
        return np.empty((0, k))
    found = []
    for rows in itertools.combinations(range(len(a)), k):
        sub = a[list(rows)]
        if abs(np.linalg.det(sub)) < 1e-12:
            continue
        x = np.linalg.solve(sub, b[list(rows)])
        if np.all(a @ x <= b + 1e-9):
            found.append(np.round(x, 12))
    if not found:
        return np.empty((0, k))
    return np.unique(np.array(found), axis=0)
