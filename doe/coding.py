"""Factors and the coded <-> actual transform, used by every other module.

A numeric factor maps its ``low``/``high`` to coded -1/+1 linearly:
``coded = (actual - centre) / half_range``. A factor may instead carry explicit
``levels`` (numeric or categorical); numeric levels still code by low=min, high=max.

Command-line spec: ``NAME=LOW:HIGH[:UNIT]`` or ``NAME=L1,L2,L3[:UNIT]`` (numeric
levels) or ``NAME=a|b|c`` (categorical levels).
"""

from __future__ import annotations

import keyword
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from doe.errors import UserError

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
# Units: SI-ish tokens joined by / * . ^ and digits, e.g. mm, m/s, kg/m^3, Hz, deg, %.
_UNIT_RE = re.compile(r"^[A-Za-z%°µ][A-Za-z0-9%°µ]*(?:[/*.^][A-Za-z0-9%°µ\-]+)*$")


#: column and model words a factor or response may not be named: plans, results tables
#: and the fitted equation use them (a factor ``seed`` would be overwritten by the run seeds,
#: ``block`` would become the blocking, ``Intercept`` garbles the equation)
RESERVED_NAMES = ("seed", "seeds", "block", "run_order", "std_order", "point_type", "run",
                  "replicate", "repetition", "repetitions", "Intercept")
RESERVED_SUFFIXES = ("_coded", "_sd")


def reserved_reason(name: str) -> str | None:
    """Why ``name`` cannot name a factor or a response, or None when it can."""
    if name.lower() in {r.lower() for r in RESERVED_NAMES}:
        return f"{name!r} is a reserved name"
    for suffix in RESERVED_SUFFIXES:
        if name.endswith(suffix):
            return f"{name!r} ends in {suffix}, which is reserved"
    return None


def check_not_reserved(name: str, what: str = "factor") -> str:
    """``name`` if no table column or model word uses it, else a one-line UserError."""
    reason = reserved_reason(name)
    if reason:
        raise UserError(f"{what} name {reason} (reserved: {', '.join(RESERVED_NAMES)}, and any "
                        f"name ending in {' or '.join(RESERVED_SUFFIXES)}); rename it")
    return name


def check_name(name: str, what: str = "factor") -> str:
    """Return ``name`` if it is a safe identifier, else raise a one-line UserError."""
    if not isinstance(name, str) or not _NAME_RE.match(name) or keyword.iskeyword(name):
        raise UserError(
            f"{what} name {name!r} is not a safe identifier: use letters, digits and _ "
            "(not starting with a digit), e.g. air_speed"
        )
    return name


def check_unit(unit: str, where: str) -> str:
    if unit and not _UNIT_RE.match(unit):
        raise UserError(f"{where}: unit {unit!r} is not a unit (examples: mm, m/s, Hz, deg, kg/m^3)")
    return unit


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise UserError(f"{where}: {text!r} is not a number") from None
    if not np.isfinite(value):
        raise UserError(f"{where}: {text!r} is not a finite number")
    return value


@dataclass(frozen=True)
class Factor:
    """One factor of a study.

    ``low``/``high`` are the actual values at coded -1/+1 (numeric factors).
    ``levels`` is an optional tuple of explicit levels: numbers for a numeric factor
    with given levels, strings for a categorical factor (``categorical=True``).
    """

    name: str
    low: float = -1.0
    high: float = 1.0
    unit: str = ""
    levels: tuple = field(default=())
    categorical: bool = False

    def __post_init__(self):
        check_name(self.name)
        check_unit(self.unit, f"factor {self.name}")
        if self.categorical:
            if len(self.levels) < 2:
                raise UserError(f"factor {self.name}: a categorical factor needs at least 2 levels")
            if len(set(self.levels)) != len(self.levels):
                raise UserError(f"factor {self.name}: repeated level in {list(self.levels)}")
            return
        for v in (self.low, self.high):
            if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise UserError(f"factor {self.name}: {v!r} is not a finite number")
        if not self.low < self.high:
            raise UserError(
                f"factor {self.name}: low ({self.low:g}) must be below high ({self.high:g})"
            )
        if self.levels:
            lv = [float(x) for x in self.levels]
            if len(set(lv)) != len(lv):
                raise UserError(f"factor {self.name}: repeated level in {lv}")

    # -- coding ---------------------------------------------------------------
    @property
    def centre(self) -> float:
        return 0.5 * (self.low + self.high)

    @property
    def half_range(self) -> float:
        return 0.5 * (self.high - self.low)

    def to_coded(self, actual):
        """Actual -> coded (-1 at ``low``, +1 at ``high``)."""
        if self.categorical:
            raise UserError(f"factor {self.name} is categorical and has no coded scale")
        return (np.asarray(actual, dtype=float) - self.centre) / self.half_range

    def to_actual(self, coded):
        """Coded -> actual."""
        if self.categorical:
            raise UserError(f"factor {self.name} is categorical and has no coded scale")
        return self.centre + np.asarray(coded, dtype=float) * self.half_range

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "low": None if self.categorical else self.low,
            "high": None if self.categorical else self.high,
            "unit": self.unit,
            "levels": list(self.levels),
            "categorical": self.categorical,
        }

    @classmethod
    def from_levels(cls, name: str, levels: Sequence, unit: str = "") -> Factor:
        """A factor with explicit levels; strings make it categorical."""
        levels = tuple(levels)
        if levels and all(isinstance(v, str) for v in levels):
            return cls(name=name, unit=unit, levels=levels, categorical=True)
        lv = tuple(float(v) for v in levels)
        if len(lv) < 2:
            raise UserError(f"factor {name}: needs at least 2 levels, got {list(levels)}")
        return cls(name=name, low=min(lv), high=max(lv), unit=unit, levels=lv)


def parse_factor(spec: str) -> Factor:
    """Parse ``NAME=LOW:HIGH[:UNIT]``, ``NAME=L1,L2,...[:UNIT]`` or ``NAME=a|b|c``.

    >>> parse_factor("air_speed=5:9:m/s")
    Factor(name='air_speed', low=5.0, high=9.0, unit='m/s', levels=(), categorical=False)
    >>> parse_factor("amplitude=20,25,30,35:mm").levels
    (20.0, 25.0, 30.0, 35.0)
    """
    where = f"--factor {spec!r}"
    if "=" not in spec:
        raise UserError(f"{where}: expected NAME=LOW:HIGH[:UNIT], e.g. width=20:80:mm")
    name, _, rest = spec.partition("=")
    name = name.strip()
    check_name(name)
    rest = rest.strip()
    if not rest:
        raise UserError(f"{where}: no range after '='; expected NAME=LOW:HIGH[:UNIT]")
    if "|" in rest:
        levels = tuple(s.strip() for s in rest.split("|"))
        if any(not s for s in levels):
            raise UserError(f"{where}: empty categorical level")
        return Factor(name=name, levels=levels, categorical=True)
    parts = rest.split(":")
    if "," in parts[0]:
        if len(parts) > 2:
            raise UserError(f"{where}: expected NAME=L1,L2,...[:UNIT]")
        unit = parts[1].strip() if len(parts) == 2 else ""
        values = [_number(s.strip(), where) for s in parts[0].split(",")]
        return Factor.from_levels(name, values, unit=unit)
    if len(parts) not in (2, 3):
        raise UserError(f"{where}: expected NAME=LOW:HIGH[:UNIT], e.g. width=20:80:mm")
    low = _number(parts[0].strip(), where)
    high = _number(parts[1].strip(), where)
    unit = parts[2].strip() if len(parts) == 3 else ""
    if not low < high:
        raise UserError(f"{where}: low ({low:g}) must be below high ({high:g})")
    return Factor(name=name, low=low, high=high, unit=unit)


def check_unique(factors: Sequence[Factor]) -> None:
    seen = set()
    for f in factors:
        if f.name in seen:
            raise UserError(f"factor {f.name!r} is given twice")
        seen.add(f.name)


def coded_name(name: str) -> str:
    """Column name of a factor's coded values in plan and result tables."""
    return f"{name}_coded"


def encode_frame(df, factors: Sequence[Factor]) -> np.ndarray:
    """Coded matrix (n x k) from the actual columns of a table."""
    return np.column_stack([f.to_coded(df[f.name].to_numpy(dtype=float)) for f in factors])


def decode_matrix(coded: np.ndarray, factors: Sequence[Factor]) -> np.ndarray:
    coded = np.atleast_2d(np.asarray(coded, dtype=float))
    return np.column_stack([f.to_actual(coded[:, j]) for j, f in enumerate(factors)])
