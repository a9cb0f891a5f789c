"""Materials and pair interactions, with the seeds' tables as named presets.

A :class:`Material` is what one substance has on its own (density, shear modulus,
Poisson's ratio); a :class:`PairInteraction` is what a pair of materials has together
(restitution, static and rolling friction, and for the linear model the spring
stiffnesses). A :class:`MaterialTable` holds both and packs them into the flat pair
table the force kernel reads (``pair_table()``, layout ``P_*`` below).

Presets (``preset(name)``):

- ``"seed002"``: seed 002_9e5344ad87556b24.txt Tables 1-2 (steel, grain, short_stalk,
  shriveled_grain), Hertz-Mindlin.
- ``"seed003"``: seed 003_ca625a8f385a6e5b.txt Tables 1-2 (filled_grain, unfilled_grain,
  steel), Hertz-Mindlin. The steel-steel pair is not given (walls never touch walls).
- ``"seed000"``: seed 000_02214a4d58b969bf.txt Table 2 (soybean on a steel sieve), the
  linear spring-dashpot: k = 25000 N/m particle-particle and 45000 N/m particle-wall,
  friction 0.402, restitution 0.7, 1000-grain mass 49.5 g. The seed gives no density;
  ``SOYBEAN_DENSITY`` = 1200 kg/m^3 is ours (a typical soybean kernel density), and it
  fixes the equivalent radius ``SOYBEAN_RADIUS`` from the grain mass. The tangential
  stiffness is not in the seed either: we use k_t = 2/7 k_n, the ratio that gives the
  tangential and normal oscillations of a solid sphere the same period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from simcore.errors import SimcoreInputError

# pair-table columns (float64[M, M, P_N])
P_DEFINED = 0      # 1 if the pair is defined
P_E_STAR = 1       # effective Young's modulus E* (Pa), 1/E* = (1-nu1^2)/E1 + (1-nu2^2)/E2
P_G_STAR = 2       # effective shear modulus G* (Pa), 1/G* = (2-nu1)/G1 + (2-nu2)/G2
P_BETA = 3         # ln e / sqrt(ln^2 e + pi^2) (<= 0)
P_MU_S = 4         # static (Coulomb) friction coefficient
P_MU_R = 5         # rolling friction coefficient (constant directional torque)
P_KN = 6           # linear normal stiffness (N/m)
P_KT = 7           # linear tangential stiffness (N/m)
P_GAMMA = 8        # linear damping ratio, -ln e / sqrt(pi^2 + ln^2 e) (seed 000 eq. 4)
P_E = 9            # coefficient of restitution
P_T_RATIO = 10     # c_t / c_n, set by the contact law: sqrt(4 G*/E*) (Hertz), sqrt(k_t/k_n) (linear)
P_N = 11

SOYBEAN_GRAIN_MASS = 49.5e-3 / 1000.0  # kg, seed 000 Table 2 (1000-grain weight 49.5 g)
SOYBEAN_DENSITY = 1200.0  # kg/m^3, our assumption (the seed gives none)
SOYBEAN_RADIUS = (3.0 * SOYBEAN_GRAIN_MASS / (4.0 * math.pi * SOYBEAN_DENSITY)) ** (1.0 / 3.0)  # m


def _number(value, what, lo=None, hi=None, lo_open=False, hi_open=False, way_out=""):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise SimcoreInputError(f"{what} = {value!r} is not a number{way_out}") from None
    bad = not math.isfinite(x)
    if lo is not None:
        bad |= x <= lo if lo_open else x < lo
    if hi is not None:
        bad |= x >= hi if hi_open else x > hi
    if bad:
        lo_s = "" if lo is None else ("(" if lo_open else "[") + f"{lo}"
        hi_s = "" if hi is None else f"{hi}" + (")" if hi_open else "]")
        raise SimcoreInputError(f"{what} = {value!r} is outside {lo_s or '(-inf'}, {hi_s or 'inf)'}{way_out}")
    return x


@dataclass(frozen=True)
class Material:
    """One substance.

    name: identifier used everywhere (``filled_grain``).
    density: kg/m^3, > 0.
    shear_modulus: G, Pa, > 0; ``None`` for a material used only with the linear model.
    poisson_ratio: nu, in [0, 0.5); ``None`` with ``shear_modulus=None``.
    """

    name: str
    density: float
    shear_modulus: float | None = None
    poisson_ratio: float | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise SimcoreInputError(f"material name {self.name!r} must be an identifier such as filled_grain")
        what = f"material {self.name}"
        object.__setattr__(self, "density", _number(self.density, f"{what}: density (kg/m^3)", 0, lo_open=True))
        if (self.shear_modulus is None) != (self.poisson_ratio is None):
            raise SimcoreInputError(f"material {self.name}: give both shear_modulus and poisson_ratio, or neither")
        if self.shear_modulus is not None:
            object.__setattr__(self, "shear_modulus", _number(self.shear_modulus, f"{what}: shear modulus (Pa)", 0,
                                                              lo_open=True))
            object.__setattr__(self, "poisson_ratio", _number(self.poisson_ratio, f"{what}: Poisson's ratio", 0.0, 0.5,
                                                              hi_open=True))

    @property
    def youngs_modulus(self) -> float:
        """E = 2 G (1 + nu), Pa (NaN without elastic constants)."""
        if self.shear_modulus is None:
            return float("nan")
        assert self.poisson_ratio is not None  # checked with shear_modulus on construction
        return 2.0 * self.shear_modulus * (1.0 + self.poisson_ratio)

    def rayleigh_time(self, radius: float) -> float:
        """Rayleigh time step T_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766) (s), the
        time a Rayleigh wave takes across a sphere of radius r (m): the base of the EDEM
        time step (seed 003 uses 20 % of it)."""
        if self.shear_modulus is None:
            raise SimcoreInputError(f"material {self.name} has no shear modulus: it cannot be used with the "
                                    "Hertz-Mindlin model; give shear_modulus and poisson_ratio")
        assert self.poisson_ratio is not None  # checked with shear_modulus on construction
        return math.pi * radius * math.sqrt(self.density / self.shear_modulus) / (0.1631 * self.poisson_ratio + 0.8766)

    def to_dict(self) -> dict:
        return {"name": self.name, "density": self.density, "shear_modulus": self.shear_modulus,
                "poisson_ratio": self.poisson_ratio}


@dataclass(frozen=True)
class PairInteraction:
    """What two materials have together.

    restitution: e, in (0, 1].
    static_friction: Coulomb mu_s >= 0.
    rolling_friction: mu_r >= 0 (torque mu_r F_n R against the relative rolling).
    normal_stiffness, tangential_stiffness: N/m, > 0, the linear model only
    (tangential defaults to 2/7 of normal).
    adhesion: work of adhesion w (J/m^2, >= 0), the cohesive laws only (``hertz_jkr``:
    pull-off force 3/2 pi w R*).
    """

    restitution: float
    static_friction: float
    rolling_friction: float = 0.0
    normal_stiffness: float | None = None
    tangential_stiffness: float | None = None
    adhesion: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "restitution", _number(self.restitution, "coefficient of restitution", 0.0, 1.0,
                                                        lo_open=True, way_out="; use a value in (0, 1], e.g. 0.5"))
        object.__setattr__(self, "static_friction", _number(self.static_friction, "static friction coefficient", 0.0))
        object.__setattr__(self, "rolling_friction", _number(self.rolling_friction, "rolling friction coefficient",
                                                             0.0))
        object.__setattr__(self, "adhesion", _number(self.adhesion, "work of adhesion (J/m^2)", 0.0))
        if self.normal_stiffness is not None:
            object.__setattr__(self, "normal_stiffness", _number(self.normal_stiffness, "normal stiffness (N/m)", 0.0,
                                                                 lo_open=True))
            kt = self.tangential_stiffness
            kt = 2.0 / 7.0 * self.normal_stiffness if kt is None else kt
            object.__setattr__(self, "tangential_stiffness", _number(kt, "tangential stiffness (N/m)", 0.0,
                                                                     lo_open=True))

    @property
    def beta(self) -> float:
        """ln e / sqrt(ln^2 e + pi^2) (EDEM, LIGGGHTS); 0 for e = 1."""
        le = math.log(self.restitution)
        return le / math.sqrt(le * le + math.pi ** 2)

    def to_dict(self) -> dict:
        return {"restitution": self.restitution, "static_friction": self.static_friction,
                "rolling_friction": self.rolling_friction, "normal_stiffness": self.normal_stiffness,
                "tangential_stiffness": self.tangential_stiffness, "adhesion": self.adhesion}


def _key(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


@dataclass(frozen=True)
class MaterialTable:
    """Materials (index = position) and their pair interactions (unordered pairs)."""

    materials: tuple
    pairs: dict = field(default_factory=dict)
    name: str = "custom"

    def __post_init__(self):
        mats = tuple(self.materials)
        names = [m.name for m in mats]
        for m in mats:
            if not isinstance(m, Material):
                raise SimcoreInputError(f"{m!r} is not a simcore.materials.Material")
        if len(set(names)) != len(names):
            raise SimcoreInputError(f"material names repeat: {names}")
        pairs = {}
        for (a, b), inter in dict(self.pairs).items():
            for n in (a, b):
                if n not in names:
                    raise SimcoreInputError(f"pair ({a}, {b}): unknown material {n!r}; known: {names}")
            if not isinstance(inter, PairInteraction):
                raise SimcoreInputError(f"pair ({a}, {b}): {inter!r} is not a PairInteraction")
            pairs[_key(a, b)] = inter
        object.__setattr__(self, "materials", mats)
        object.__setattr__(self, "pairs", pairs)

    @property
    def names(self) -> list[str]:
        return [m.name for m in self.materials]

    def index(self, name: str) -> int:
        """Index of material ``name``; SimcoreInputError naming the known ones otherwise."""
        for k, m in enumerate(self.materials):
            if m.name == name:
                return k
        raise SimcoreInputError(f"unknown material {name!r}; known in table {self.name!r}: {self.names}")

    def __getitem__(self, name: str) -> Material:
        return self.materials[self.index(name)]

    def __contains__(self, name) -> bool:
        return name in self.names

    def pair(self, a: str, b: str) -> PairInteraction:
        self.index(a), self.index(b)
        try:
            return self.pairs[_key(a, b)]
        except KeyError:
            raise SimcoreInputError(f"no interaction given for the pair ({a}, {b}) in table {self.name!r}; "
                                    "add it with MaterialTable(..., pairs={(a, b): PairInteraction(...)})") from None

    def pair_table(self) -> np.ndarray:
        """float64[M, M, P_N], symmetric: the mixing rules of the pair constants (E*, G*
        from the two materials, the pair's own values); undefined pairs have P_DEFINED = 0.
        The columns a contact law adds (P_T_RATIO, cohesion) are set by the law
        (simcore.contact.ContactLaw.pair_table), the table the engine uses."""
        m = len(self.materials)
        tab = np.zeros((m, m, P_N))
        for i, a in enumerate(self.materials):
            for j, b in enumerate(self.materials):
                inter = self.pairs.get(_key(a.name, b.name))
                if inter is None:
                    continue
                row = tab[i, j]
                row[P_DEFINED] = 1.0
                if a.shear_modulus is not None and b.shear_modulus is not None:
                    row[P_E_STAR] = 1.0 / ((1 - a.poisson_ratio ** 2) / a.youngs_modulus
                                           + (1 - b.poisson_ratio ** 2) / b.youngs_modulus)
                    row[P_G_STAR] = 1.0 / ((2 - a.poisson_ratio) / a.shear_modulus
                                           + (2 - b.poisson_ratio) / b.shear_modulus)
                row[P_BETA] = inter.beta
                row[P_MU_S] = inter.static_friction
                row[P_MU_R] = inter.rolling_friction
                if inter.normal_stiffness is not None:
                    row[P_KN] = inter.normal_stiffness
                    row[P_KT] = inter.tangential_stiffness
                row[P_GAMMA] = -inter.beta
                row[P_E] = inter.restitution
        return tab

    def to_dict(self) -> dict:
        return {"name": self.name, "materials": [m.to_dict() for m in self.materials],
                "pairs": [{"a": a, "b": b, **p.to_dict()} for (a, b), p in sorted(self.pairs.items())]}


def _table(name, materials, rows) -> MaterialTable:
    return MaterialTable(tuple(materials), {(a, b): PairInteraction(*vals) for a, b, *vals in rows}, name)


def seed002() -> MaterialTable:
    """Seed 002_9e5344ad87556b24.txt Table 1 (materials) and Table 2 (pairs:
    rolling friction, static friction, restitution as printed)."""
    mats = [Material("steel", 7850, 1e10, 0.30), Material("grain", 1280, 2.1e5, 0.25),
            Material("short_stalk", 160, 4.4e3, 0.45), Material("shriveled_grain", 190, 2.0e5, 0.35)]
    # (a, b, restitution, static friction, rolling friction)
    rows = [("grain", "grain", 0.43, 0.75, 0.25), ("grain", "short_stalk", 0.36, 0.50, 0.17),
            ("grain", "shriveled_grain", 0.42, 0.84, 0.28), ("grain", "steel", 0.45, 0.35, 0.12),
            ("shriveled_grain", "shriveled_grain", 0.38, 0.93, 0.31), ("shriveled_grain", "steel", 0.39, 0.53, 0.18),
            ("shriveled_grain", "short_stalk", 0.31, 0.77, 0.24), ("short_stalk", "short_stalk", 0.22, 0.46, 0.15),
            ("short_stalk", "steel", 0.29, 0.26, 0.10)]
    return _table("seed002", mats, rows)


def seed003() -> MaterialTable:
    """Seed 003_ca625a8f385a6e5b.txt Table 1 (materials) and Table 2 (pairs)."""
    mats = [Material("filled_grain", 1380, 2e6, 0.30), Material("unfilled_grain", 100, 1e6, 0.40),
            Material("steel", 7800, 7.992e10, 0.29)]
    rows = [("filled_grain", "filled_grain", 0.2, 1.0, 0.01), ("filled_grain", "unfilled_grain", 0.2, 0.8, 0.01),
            ("filled_grain", "steel", 0.5, 0.7, 0.01), ("unfilled_grain", "unfilled_grain", 0.2, 0.7, 0.01),
            ("unfilled_grain", "steel", 0.2, 0.8, 0.01)]
    return _table("seed003", mats, rows)


def seed000() -> MaterialTable:
    """Seed 000_02214a4d58b969bf.txt Table 2: soybean, linear spring-dashpot."""
    mats = [Material("soybean", SOYBEAN_DENSITY), Material("steel", 7850)]
    rows = [("soybean", "soybean", 0.7, 0.402, 0.0, 25000.0), ("soybean", "steel", 0.7, 0.402, 0.0, 45000.0)]
    return _table("seed000", mats, rows)


PRESETS = {"seed000": seed000, "seed002": seed002, "seed003": seed003}


def preset(name: str) -> MaterialTable:
    """A named material table: one of ``PRESETS``."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise SimcoreInputError(f"unknown material preset {name!r}; known: {sorted(PRESETS)}") from None
