"""The value every design function returns: coded points in standard order, labelled."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from doe.errors import UserError


@dataclass(frozen=True)
class CodedDesign:
    """A design in coded units, standard order.

    ``coded`` is n x k (coded -1/+1 at a factor's low/high; axial points may lie
    beyond); ``point_type`` names each row (factorial, axial, center, edge, ...);
    ``block`` is the 1-based block of each row; ``info`` carries what the family
    knows about itself (alpha, generators, alias structure, centre counts ...).
    """

    coded: np.ndarray
    point_type: tuple
    block: np.ndarray
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        coded = np.atleast_2d(np.asarray(self.coded, dtype=float))
        object.__setattr__(self, "coded", coded)
        block = np.asarray(self.block, dtype=int).reshape(-1)
        object.__setattr__(self, "block", block)
        object.__setattr__(self, "point_type", tuple(self.point_type))
        if len(self.point_type) != coded.shape[0] or block.shape[0] != coded.shape[0]:
            raise ValueError("CodedDesign: point_type and block must have one entry per row")

    @property
    def runs(self) -> int:
        return int(self.coded.shape[0])


def labelled(coded, point_type: str, block: int = 1) -> CodedDesign:
    coded = np.atleast_2d(np.asarray(coded, dtype=float))
    n = coded.shape[0]
    return CodedDesign(coded, (point_type,) * n, np.full(n, block))


def stack(*parts: CodedDesign, info: dict | None = None) -> CodedDesign:
    """Rows of several labelled parts, in the order given."""
    kept = [p for p in parts if p.runs and p.coded.size]
    return CodedDesign(
        np.vstack([p.coded for p in kept]),
        sum((p.point_type for p in kept), ()),
        np.concatenate([p.block for p in kept]),
        dict(info or {}),
    )


def center_points(k: int, n: int, block: int = 1) -> CodedDesign:
    n = check_count(n, "center (number of centre points)")
    return labelled(np.zeros((n, k)), "center", block) if n else CodedDesign(np.zeros((0, k)), (), np.zeros(0, int))


def check_count(value, what: str, minimum: int = 0) -> int:
    """A whole number >= minimum, or a UserError naming the option."""
    if isinstance(value, bool):
        raise UserError(f"{what} must be a whole number, not {value!r}")
    try:
        as_float = float(value)
    except (TypeError, ValueError):
        raise UserError(f"{what} must be a whole number, not {value!r}") from None
    if not as_float.is_integer() or as_float < minimum:
        raise UserError(f"{what} must be a whole number >= {minimum}, not {value!r}")
    return int(as_float)


def check_k(k: int, design: str, low: int, high: int | None = None) -> int:
    k = check_count(k, f"{design}: number of factors", 1)
    if k < low or (high is not None and k > high):
        span = f"{low} to {high}" if high is not None else f"at least {low}"
        raise UserError(f"{design} needs {span} numeric factors; got {k}")
    return k
