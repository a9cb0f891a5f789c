"""The experiment plan: a design laid on real factors, with run order, blocks and seed.

``make_plan("bbd", factors, center=3, seed=7)`` builds the coded design (standard
order), replicates it, assigns blocks and a random run order fixed by the seed.
``write_plan`` writes the CSV (``std_order, run_order, block, point_type`` then, per
factor, the actual value in ``name`` and the coded one in ``name_coded``; a
categorical factor has its level in ``name`` and no coded column; its coded array
holds the level index 0, 1, ...) and a JSON sidecar ``<file>.json`` with design,
seed, options and factor units. ``read_plan`` reads it back.
"""

from __future__ import annotations

import json
import secrets
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from doe.coding import Factor, check_not_reserved, check_unique, coded_name
from doe.data import sidecar_path  # (kept in doe.data: reading a table must not import the designs)
from doe.designs import DESIGNS, CodedDesign, _base
from doe.designs.box_behnken import box_behnken
from doe.designs.composite import ccd, general_rotary, orthogonal_rotational
from doe.designs.constraints import feasible, parse_constraints, vertices
from doe.designs.doptimal import d_optimal
from doe.designs.factorial import factorial2, general_full
from doe.designs.fractional import fractional
from doe.designs.lhs import latin_hypercube
from doe.designs.ofat import ofat
from doe.designs.plackett_burman import plackett_burman
from doe.designs.taguchi import taguchi
from doe.errors import UserError
from doe.files import write_atomic_group
from doe.terms import resolve_model

META_COLUMNS = ("std_order", "run_order", "block", "point_type")


@dataclass(frozen=True)
class Plan:
    """A plan: ``coded`` (n x k, standard order) with labels; seed and options recorded.

    ``std_order`` is 1..n; ``run_order[i]`` is the position (1-based) at which standard
    run i is carried out; ``block`` is 1-based; ``info`` is what the design family
    reports (alpha, generators, alias chains, centre counts ...).
    """

    design: str
    factors: tuple
    coded: np.ndarray
    std_order: np.ndarray
    run_order: np.ndarray
    block: np.ndarray
    point_type: tuple
    seed: int | None
    options: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    @property
    def runs(self) -> int:
        return int(self.coded.shape[0])

    @property
    def names(self) -> list[str]:
        return [f.name for f in self.factors]

    @property
    def actual(self) -> np.ndarray:
        """Actual values, standard order (object array if a factor is categorical)."""
        cols = []
        for j, f in enumerate(self.factors):
            if f.categorical:
                cols.append(np.array([f.levels[int(i)] for i in self.coded[:, j]], dtype=object))
            else:
                cols.append(f.to_actual(self.coded[:, j]))
        if any(f.categorical for f in self.factors):
            return np.column_stack([c.astype(object) for c in cols])
        return np.column_stack(cols)

    def to_frame(self, order: str = "run") -> pd.DataFrame:
        """The plan table, sorted by run order (``order="std"`` for standard order)."""
        data = {"std_order": self.std_order, "run_order": self.run_order, "block": self.block,
                "point_type": list(self.point_type)}
        for j, f in enumerate(self.factors):
            if f.categorical:
                data[f.name] = [f.levels[int(i)] for i in self.coded[:, j]]
            else:
                data[f.name] = f.to_actual(self.coded[:, j])
                data[coded_name(f.name)] = self.coded[:, j]
        frame = pd.DataFrame(data)
        if order == "run":
            frame = frame.sort_values("run_order", kind="stable")
        return frame.reset_index(drop=True)

    def to_dict(self) -> dict:
        return {
            "design": self.design,
            "factors": [f.to_dict() for f in self.factors],
            "seed": self.seed,
            "runs": self.runs,
            "options": _jsonable(self.options),
            "info": _jsonable(self.info),
            "rows": _jsonable(self.to_frame().to_dict(orient="records")),
        }


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


# -- building -----------------------------------------------------------------

def _numeric(factors, design):
    bad = [f.name for f in factors if f.categorical]
    if bad:
        raise UserError(f"{design} needs numeric factors; {', '.join(bad)} is categorical "
                        "(use full, taguchi or ofat)")


def _level_count(value, f, default):
    if isinstance(value, dict):
        value = value.get(f.name, default)
    elif isinstance(value, (list, tuple)):
        raise UserError(f"levels must be one whole number, or a table of factor name = number of levels; "
                        f"not {list(value)} (explicit level values go in the factor: NAME=L1,L2,L3)")
    return _base.check_count(default if value is None else value, f"levels of {f.name}", 2)


def coded_levels(f: Factor, levels=None, default: int = 2) -> list[float]:
    """A factor's levels in coded units (level indices for a categorical factor)."""
    if f.categorical:
        return [float(i) for i in range(len(f.levels))]
    if f.levels:
        return [float(v) for v in f.to_coded(np.array(f.levels, dtype=float))]
    n = _level_count(levels, f, default)
    return [float(v) for v in np.linspace(-1.0, 1.0, n)]


def _hold(hold, factors) -> list[float]:
    """Held values (actual units; default the centre, or the first categorical level) -> coded."""
    given = {}
    if isinstance(hold, str):
        hold = [h for h in hold.split(",") if h.strip()]
    if isinstance(hold, (list, tuple)):
        for item in hold:
            if "=" not in str(item):
                raise UserError(f"ofat: hold {item!r} must be NAME=VALUE, e.g. frequency=4")
            name, _, value = str(item).partition("=")
            given[name.strip()] = value.strip()
    elif isinstance(hold, dict):
        given = dict(hold)
    elif hold is not None:
        raise UserError(f"ofat: hold must be NAME=VALUE pairs, not {hold!r}")
    names = {f.name: f for f in factors}
    for name in given:
        if name not in names:
            raise UserError(f"ofat: hold names {name!r}, which is not a factor ({', '.join(names)})")
    out = []
    for f in factors:
        if f.name not in given:
            out.append(0.0)  # the centre, or a categorical factor's first level
            continue
        value = given[f.name]
        if f.categorical:
            if str(value) not in f.levels:
                raise UserError(f"ofat: hold {f.name}={value!r} is not one of its levels {list(f.levels)}")
            out.append(float(f.levels.index(str(value))))
        else:
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise UserError(f"ofat: hold {f.name}={value!r} is not a number") from None
            if not np.isfinite(number):
                raise UserError(f"ofat: hold {f.name}={value!r} is not a finite number")
            out.append(float(f.to_coded(number)))
    return out


def _candidates(factors, levels, constraints, default, given=None):
    """Candidate points (coded): a grid of levels plus the region's vertices, or ``given``.

    ``given`` is a CSV path or a list of rows, in actual units, one column per factor.
    """
    if given is not None:
        cand = _given_candidates(given, factors)
    else:
        grids = [coded_levels(f, levels, default) for f in factors]
        cand = general_full(grids).coded
        if constraints:
            cand = np.vstack([cand, vertices(constraints, len(factors))])
            cand = np.unique(np.round(cand, 12), axis=0)
    ok = feasible(cand, constraints)
    if not ok.any():
        raise UserError("doptimal: no candidate point satisfies the constraints; check their direction and values")
    return cand[ok]


def _given_candidates(given, factors) -> np.ndarray:
    names = [f.name for f in factors]
    if isinstance(given, (str, Path)):
        try:
            frame = pd.read_csv(given)
        except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
            raise UserError(f"doptimal: candidates file {given} cannot be read as CSV ({exc})") from None
        missing = [n for n in names if n not in frame.columns]
        if missing:
            raise UserError(f"doptimal: candidates file {given} has no column(s) {', '.join(missing)}")
        where = f"candidates file {given}"
        table = frame[names]
    else:
        table = pd.DataFrame(list(given), columns=names) if len(given) else pd.DataFrame(columns=names)
        where = "candidates"
    values = table.apply(pd.to_numeric, errors="coerce")
    if values.isna().to_numpy().any():
        i, j = map(int, np.argwhere(values.isna().to_numpy())[0])
        raise UserError(f"doptimal: {where}, row {i + 1}, column {names[j]}: {table.iloc[i, j]!r} is not a number")
    if values.empty:
        raise UserError(f"doptimal: {where} has no rows")
    return np.column_stack([f.to_coded(values[f.name].to_numpy(float)) for f in factors])


def _build(design, factors, center, blocks, seed, opts) -> CodedDesign:
    k = len(factors)
    names = [f.name for f in factors]

    def take(key, default):
        # a study file or caller may pass None for "not set": use the design's default
        value = opts.pop(key, None)
        return default if value is None else value

    if design == "full":
        levels = take("levels", None)
        d = general_full([coded_levels(f, levels, 2) for f in factors])
        if center:
            _numeric(factors, "full with centre points")
            d = _base.stack(d, _base.center_points(k, _base.check_count(center, "center")), info=d.info)
        return d
    if design == "taguchi":
        array = take("array", None)
        levels = take("levels", None)
        default = 3
        if array is not None and levels is None:
            from doe.designs.taguchi import column_levels, orthogonal_array
            have = set(column_levels(orthogonal_array(array)))
            default = have.pop() if len(have) == 1 else 3
        grids = [coded_levels(f, levels, default) for f in factors]
        d = taguchi([len(g) for g in grids], array=array, columns=take("columns", None))
        coded = np.column_stack([np.asarray(g)[d.coded[:, j].astype(int)] for j, g in enumerate(grids)])
        return CodedDesign(coded, d.point_type, d.block, d.info)
    if design == "ofat":
        levels = take("levels", None)
        grids = [coded_levels(f, levels, 3) for f in factors]
        return ofat(grids, _hold(take("hold", None), factors), unique=bool(take("unique", False)))
    _numeric(factors, design)
    if design == "factorial2":
        d = factorial2(k, center or 0)
    elif design == "fractional":
        d = fractional(k, generators=take("generators", None), resolution=take("resolution", None),
                       runs=take("runs", None), center=center or 0, names=names)
    elif design == "pb":
        d = plackett_burman(k, runs=take("runs", None), center=center or 0)
    elif design == "ccd":
        return ccd(k, alpha=take("alpha", "rotatable"), face=take("face", "circumscribed"), center=center,
                   blocks=blocks, generators=take("generators", None), resolution=take("resolution", None),
                   names=names)
    elif design in ("orthogonal_rotational", "general_rotary"):
        fn = orthogonal_rotational if design == "orthogonal_rotational" else general_rotary
        return fn(k, center=center, generators=take("generators", None), resolution=take("resolution", None),
                  names=names)
    elif design == "bbd":
        return box_behnken(k, center=center, blocks=blocks)
    elif design == "lhs":
        return latin_hypercube(k, runs=take("runs", 10 * k), seed=seed, iterations=take("iterations", 50))
    elif design == "doptimal":
        terms = resolve_model(take("model", "quadratic"), names)
        constraints = parse_constraints(take("constraints", None), factors)
        degree = max((sum(t) for t in terms), default=1)
        default_levels = max(degree + 1, 5 if constraints else 3)
        cand = _candidates(factors, take("levels", None), constraints, default_levels, take("candidates", None))
        distinct = bool(take("distinct", True))
        # default: the model's coefficients plus 5 runs for lack of fit, as far as the candidates allow
        default_runs = len(terms) + 1 + 5
        runs = take("runs", min(default_runs, len(cand)) if distinct else default_runs)
        d = d_optimal(cand, terms, runs, seed, starts=take("starts", 10), distinct=distinct)
        d.info["constraints"] = [c.text for c in constraints]
        return d
    else:  # pragma: no cover - guarded by make_plan
        raise UserError(f"unknown design {design!r}")
    if blocks > 1:
        d = _block_two_level(d, k, blocks, names)
    return d


def _block_two_level(d: CodedDesign, k: int, blocks: int, names) -> CodedDesign:
    from doe.designs.blocking import block_of, block_words
    from doe.designs.fractional import parse_generators
    from doe.designs.words import span, word_factors

    defining = span([w | 1 << j for j, w, _ in parse_generators(d.info.get("generators", []), k)])
    words, warning = block_words(k, blocks, defining)
    two_level = np.array([p == "factorial" for p in d.point_type])
    block = np.ones(d.runs, int)
    block[two_level] = block_of(d.coded[two_level], words)
    centres = np.flatnonzero(~two_level)
    if len(centres) % blocks:
        raise UserError(f"{len(centres)} centre points cannot be shared equally by {blocks} blocks")
    block[centres] = np.repeat(np.arange(1, blocks + 1), len(centres) // blocks)
    order = np.argsort(block, kind="stable")
    info = dict(d.info, block_generators=[":".join(names[i] for i in word_factors(w)) for w in words])
    if warning:
        info["warning_blocks"] = warning
    return CodedDesign(d.coded[order], tuple(np.array(d.point_type)[order]), block[order], info)


#: the most runs a plan may have unless the caller raises it (``doe design --max-runs``):
#: ``--center 1e9`` would otherwise fill the memory before any message
MAX_PLAN_RUNS = 100_000


def _check_size(what: str, count: float, max_runs: int) -> None:
    if count > max_runs:
        raise UserError(f"{what} gives more than {max_runs} runs, the limit of a plan; "
                        "raise it with --max-runs N if you mean it")


def _centre_counts(center) -> list[float]:
    items = center.split(",") if isinstance(center, str) else (
        list(center) if isinstance(center, (list, tuple)) else [center])
    out = []
    for item in items:
        try:
            out.append(float(item))
        except (TypeError, ValueError):
            pass  # a malformed count is refused by the design itself
    return out


def make_plan(design: str, factors: Sequence[Factor], *, center=None, replicates: int = 1,
              seed: int | None = None, randomize: bool = True, blocks=1,
              max_runs: int = MAX_PLAN_RUNS, **options) -> Plan:
    """Build a plan. ``design`` is a name in ``doe.designs.DESIGNS``.

    ``center``: centre points (CCD: one count or [factorial, axial]); ``replicates``:
    copies of the whole design; ``blocks``: a count the design supports, or
    ``"replicates"`` for one block per replicate; ``seed``: fixes the run order and
    any random search (drawn and recorded when not given); ``max_runs``: the size
    limit (``MAX_PLAN_RUNS``). Other options by design: see ``doe.designs.DESIGNS`` and
    docs/designs.md.
    """
    key = str(design).strip().lower()
    if key not in DESIGNS:
        raise UserError(f"unknown design {design!r}: use one of {', '.join(DESIGNS)}")
    factors = tuple(factors)
    if not factors:
        raise UserError("a plan needs at least one factor (--factor NAME=LOW:HIGH)")
    for f in factors:
        if not isinstance(f, Factor):
            raise UserError(f"factors must be doe.coding.Factor, not {type(f).__name__}")
    check_unique(factors)
    for f in factors:
        check_not_reserved(f.name)
    replicates = _base.check_count(replicates, "replicates", 1)
    _check_size(f"replicates {replicates}", replicates, max_runs)
    for count in _centre_counts(center):
        _check_size(f"center {count:g}", count, max_runs)
    if seed is None:
        seed = secrets.randbits(31)
    seed = _base.check_count(seed, "seed")
    per_replicate_blocks = isinstance(blocks, str) and blocks.strip().lower() in ("replicate", "replicates")
    design_blocks = 1 if per_replicate_blocks else _base.check_count(blocks, "blocks", 1)
    allowed = DESIGNS[key].options
    unknown = [o for o in options if o not in allowed]
    if unknown:
        raise UserError(f"{key} does not take option(s) {', '.join(unknown)}; it takes "
                        f"{', '.join(allowed) or 'no options'} (plus center, replicates, seed, blocks)")
    if center is not None and "center" not in allowed:
        raise UserError(f"{key} does not take centre points")
    if design_blocks > 1 and "blocks" not in allowed:
        raise UserError(f"{key} does not take blocks; use blocks = \"replicates\" with replicates > 1")
    design_seed, order_seed = np.random.SeedSequence(seed).generate_state(2)
    opts = dict(options)
    d = _build(key, factors, center, design_blocks, int(design_seed), opts)
    n = d.runs
    _check_size(f"{n} runs x replicates {replicates}", n * replicates, max_runs)
    coded = np.tile(d.coded, (replicates, 1))
    point_type = d.point_type * replicates
    nb = int(d.block.max())
    block = np.concatenate([d.block + (r * nb if per_replicate_blocks else 0) for r in range(replicates)])
    std_order = np.arange(1, n * replicates + 1)
    run_order = np.empty_like(std_order)
    rng = np.random.default_rng(int(order_seed))
    position = 0
    for b in sorted(set(block.tolist())):
        rows = np.flatnonzero(block == b)
        if randomize:
            rows = rng.permutation(rows)
        run_order[rows] = np.arange(position + 1, position + len(rows) + 1)
        position += len(rows)
    record = {"center": center, "replicates": replicates, "randomize": bool(randomize),
              "blocks": blocks, **options}
    return Plan(key, factors, coded, std_order, run_order, block, point_type, seed,
                _jsonable(record), _jsonable(d.info))


# -- files --------------------------------------------------------------------

def write_plan(plan: Plan, path) -> Path:
    """Write the plan CSV (run order) and its JSON sidecar, together and atomically."""
    path = Path(path)
    csv_text = plan.to_frame().to_csv(index=False, float_format="%.15g")
    meta = plan.to_dict()
    meta.pop("rows")
    # the plan first, renamed last: a sidecar never stands without its plan
    write_atomic_group([(path, csv_text), (sidecar_path(path), json.dumps(meta, indent=2) + "\n")],
                       make_parents=True, what="plan file")
    return path


def _numeric_column(df, col, path):
    values = pd.to_numeric(df[col], errors="coerce")
    bad = values.isna() & df[col].notna() | df[col].isna()
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        raise UserError(f"{path}: column {col!r}, data row {row + 1}: {df[col].iloc[row]!r} is not a number")
    return values.to_numpy(dtype=float)


def _recover_factor(name, actual, coded, path, meta) -> Factor:
    points: dict[float, float] = {}
    for a, c in zip(actual, coded):
        points.setdefault(round(c, 9), a)
    if len(points) < 2:
        raise UserError(f"{path}: factor {name!r} has one coded level only; its low/high cannot be recovered")
    slope, intercept = np.polyfit(coded, actual, 1)
    resid = actual - (intercept + slope * coded)
    scale = max(1.0, float(np.abs(actual).max()))
    if np.abs(resid).max() > 1e-6 * scale or slope <= 0:
        row = int(np.argmax(np.abs(resid)))
        raise UserError(f"{path}: factor {name!r}, data row {row + 1}: actual {actual[row]:g} does not match "
                        f"coded {coded[row]:g}; fix one of the two columns")
    low, high = intercept - slope, intercept + slope
    low, high = float(np.round(low, 10)), float(np.round(high, 10))
    unit = meta.get("unit", "") if meta else ""
    levels = tuple(meta.get("levels", ())) if meta else ()
    return Factor(name=name, low=low, high=high, unit=unit, levels=levels)


def _given_factor_columns(df, factors, path):
    coded_cols = []
    for f in factors:
        if f.name not in df.columns:
            raise UserError(f"{path}: no column {f.name!r} for factor {f.name} "
                            f"(columns: {', '.join(map(str, df.columns))})")
        if f.categorical:
            values = df[f.name].astype(str).str.strip()
            bad = sorted(set(values) - set(f.levels))
            if bad:
                raise UserError(f"{path}: factor {f.name!r} has level(s) {bad} not in {list(f.levels)}")
            coded_cols.append(np.array([f.levels.index(v) for v in values], dtype=float))
        else:
            coded_cols.append(f.to_coded(_numeric_column(df, f.name, path)))
    return coded_cols


def read_plan(path, factors: Sequence[Factor] | None = None) -> Plan:
    """Read a plan CSV written by ``write_plan`` (or typed by hand with the same columns).

    Numeric factors are the columns ``name`` with a partner ``name_coded``; low/high
    come from the two. Text columns without a partner are categorical factors. The
    sidecar ``<file>.json``, when present, supplies design, seed, options and units.
    With ``factors`` given, only their actual-value columns are read and coded by them
    (a published table typed with actual values only).
    """
    path = Path(path)
    if not path.exists():
        raise UserError(f"plan file {path} does not exist")
    try:
        df = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not a readable CSV ({str(exc).splitlines()[0]})") from None
    meta = {}
    side = sidecar_path(path)
    if side.exists():
        try:
            meta = json.loads(side.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise UserError(f"{side}: not valid JSON; delete it or rewrite the plan") from None
    declared = {f["name"]: f for f in meta.get("factors", [])} if isinstance(meta.get("factors"), list) else {}
    n = len(df)
    if n == 0:
        raise UserError(f"{path}: the plan has no runs")
    if factors is not None:
        factors = list(factors)
        check_unique(factors)
        coded_cols = _given_factor_columns(df, factors, path)
        columns = []
    else:
        factors, coded_cols = [], []
        columns = list(df.columns)
    for col in columns:
        if col in META_COLUMNS or col.endswith("_coded"):
            continue
        if coded_name(col) in df.columns:
            actual = _numeric_column(df, col, path)
            coded = _numeric_column(df, coded_name(col), path)
            factors.append(_recover_factor(col, actual, coded, path, declared.get(col)))
            coded_cols.append(coded)
        elif (declared.get(col, {}).get("categorical")) or (not declared and df[col].dtype == object):
            values = df[col].astype(str).str.strip()
            std = pd.to_numeric(df["std_order"], errors="coerce") if "std_order" in df else pd.Series(range(n))
            order = np.argsort(std.to_numpy(), kind="stable")
            levels = tuple(declared[col]["levels"]) if col in declared else \
                tuple(dict.fromkeys(values.iloc[order].tolist()))
            missing = sorted(set(values) - set(levels))
            if missing:
                raise UserError(f"{path}: factor {col!r} has level(s) {missing} not in {list(levels)}")
            factors.append(Factor(name=col, levels=levels, categorical=True))
            coded_cols.append(np.array([levels.index(v) for v in values], dtype=float))
    if not factors:
        raise UserError(f"{path}: no factor columns found; a numeric factor needs NAME and NAME_coded columns")
    check_unique(factors)
    std_order = _numeric_column(df, "std_order", path).astype(int) if "std_order" in df else np.arange(1, n + 1)
    run_order = _numeric_column(df, "run_order", path).astype(int) if "run_order" in df else std_order.copy()
    block = _numeric_column(df, "block", path).astype(int) if "block" in df else np.ones(n, int)
    point_type = df["point_type"].astype(str).tolist() if "point_type" in df else ["unknown"] * n
    if sorted(std_order.tolist()) != list(range(1, n + 1)):
        raise UserError(f"{path}: std_order must number the runs 1..{n} once each")
    order = np.argsort(std_order)
    coded = np.column_stack(coded_cols)[order]
    return Plan(str(meta.get("design", "imported")), tuple(factors), coded, std_order[order], run_order[order],
                block[order], tuple(np.array(point_type, dtype=object)[order]), meta.get("seed"),
                meta.get("options", {}), meta.get("info", {}))
