"""Study files: load and validate ``experiments/studies/*.toml``.

A study is data: the device (a registry name or ``package.module:function``), the
design and its options, the factors with their ranges and the device parameter each
one sets, fixed device parameters, replicates, the random seed, the responses with
their optimisation goals, and the model to fit. A measured data set takes the place
of the device with ``data = "file.csv"`` (the runs already exist).

Every problem is a :class:`doe.errors.UserError` naming the file, the line and the
key, e.g. ``winnower_bbd.toml:14: [[factor]] #2: unknown key 'paramter' (known: ...)``.
The file format is documented in ``docs/studies.md``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import tomllib

from doe.coding import RESERVED_NAMES, RESERVED_SUFFIXES, Factor, check_name, check_unique, reserved_reason
from doe.errors import UserError

GOALS = ("max", "min", "target", "range", "none")

_STUDY_KEYS = {"name", "description", "device", "data", "seed", "replicates", "repetitions",
               "model", "reduce", "alpha_out", "transform", "block", "timeout"}
_DESIGN_KEYS_FIXED = {"type"}  # every other [design] key goes to doe.plan.make_plan
_FACTOR_KEYS = {"name", "low", "high", "levels", "unit", "parameter"}
_RESPONSE_KEYS = {"name", "goal", "low", "high", "target", "weight", "importance", "unit",
                  "bounds"}
_TOP_KEYS = {"study", "design", "factor", "fixed", "response"}

#: the most runs a study may ask for without --max-runs (a plan of 1e8 runs fills the memory)
MAX_RUNS = 10_000


def _reserved_message(reason: str) -> str:
    return (f"{reason} (reserved: {', '.join(RESERVED_NAMES)}, and any name ending in "
            f"{' or '.join(RESERVED_SUFFIXES)}); rename it")


@dataclass(frozen=True)
class StudyFactor:
    """A design factor and the device parameter it sets.

    ``factor`` carries the name, the range (actual values at coded -1/+1), the unit
    and any explicit levels (``doe.coding.Factor``); ``parameter`` is the keyword of
    the device's ``simulate(params, seed)`` that receives the factor's actual value.
    """

    factor: Factor
    parameter: str

    @property
    def name(self) -> str:
        return self.factor.name

    def to_dict(self) -> dict:
        return {**self.factor.to_dict(), "parameter": self.parameter}


@dataclass(frozen=True)
class Response:
    """A response to analyse, with its optimisation goal (Derringer-Suich).

    ``goal`` is one of max, min, target, range, none. ``low``/``high`` are the limits
    of the desirability ramp (in the response's unit); ``target`` is required for the
    target goal and must lie in [low, high]. ``weight`` (0.1-10) shapes the ramp and
    ``importance`` (1-5) weights the response in the overall desirability.
    ``bounds`` are the physical bounds (e.g. 0-100 for a rate in %): the optimiser
    warns when a prediction leaves them.
    """

    name: str
    goal: str = "none"
    low: float | None = None
    high: float | None = None
    target: float | None = None
    weight: float = 1.0
    importance: int = 3
    unit: str = ""
    bounds: tuple | None = None

    def to_dict(self) -> dict:
        return {"name": self.name, "goal": self.goal, "low": self.low, "high": self.high,
                "target": self.target, "weight": self.weight,
                "importance": self.importance, "unit": self.unit,
                "bounds": None if self.bounds is None else list(self.bounds)}


@dataclass(frozen=True)
class Study:
    """A validated study file.

    ``design_options`` are passed to ``doe.plan.make_plan`` as keyword options
    (``center``, ``alpha``, ``hold`` ...). ``fixed`` are device parameters held for
    every run. ``timeout`` is the per-run limit in seconds (None: no limit).
    """

    name: str
    path: Path
    description: str
    device: str | None
    data: Path | None
    design: str | None
    design_options: Mapping[str, Any]
    factors: tuple[StudyFactor, ...]
    fixed: Mapping[str, Any]
    responses: tuple[Response, ...]
    seed: int
    replicates: int = 1
    repetitions: int = 1
    model: str = "quadratic"
    reduce: bool = False
    alpha_out: float = 0.1
    transform: str | None = None
    block: str | None = None
    timeout: float | None = None
    device_target: str | None = None  # package.module:function, once the device was allowed

    @property
    def doe_factors(self) -> list[Factor]:
        return [sf.factor for sf in self.factors]

    @property
    def response_names(self) -> list[str]:
        return [r.name for r in self.responses]

    @property
    def simulated(self) -> bool:
        return self.device is not None

    def device_params(self, actual: Mapping[str, Any], preset: str | None = None) -> dict:
        """Device parameters of one run: the fixed ones plus each factor's actual value."""
        params = dict(self.fixed)
        for sf in self.factors:
            value = actual[sf.name]
            params[sf.parameter] = value if isinstance(value, str) else float(value)
        if preset is not None:
            params["preset"] = preset
        return params

    def to_dict(self) -> dict:
        return {
            "name": self.name, "path": str(self.path), "description": self.description,
            "device": self.device, "data": None if self.data is None else str(self.data),
            "design": self.design,
            "design_options": {k: str(v) if isinstance(v, Path) else v
                               for k, v in self.design_options.items()},
            "factors": [f.to_dict() for f in self.factors], "fixed": dict(self.fixed),
            "responses": [r.to_dict() for r in self.responses], "seed": self.seed,
            "replicates": self.replicates, "repetitions": self.repetitions,
            "model": self.model, "reduce": self.reduce,
            "alpha_out": self.alpha_out, "transform": self.transform, "block": self.block,
            "timeout": self.timeout,
        }

    def definition(self) -> dict:
        """What decides the runs and their results: a ledger belongs to one definition."""
        d = self.to_dict()
        keep = ("device", "data", "design", "design_options", "factors", "fixed", "seed",
                "replicates", "repetitions")
        out = {k: d[k] for k in keep}
        out["responses"] = [r.name for r in self.responses]
        # a plan or data file is part of the definition: its content, not only its name
        for key, file in (("data_sha256", self.data), ("plan_sha256", self.design_options.get("plan"))):
            if file is not None:
                out[key] = _file_hash(file)
        return out

    def definition_hash(self) -> str:
        return _hash(self.definition())

    def analysis_hash(self) -> str:
        """The definition plus what the analysis and the optimum depend on."""
        d = self.to_dict()
        keep = ("model", "reduce", "alpha_out", "transform", "block", "responses")
        return _hash({"definition": self.definition_hash(), **{k: d[k] for k in keep}})


def _file_hash(path) -> str | None:
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def _hash(obj) -> str:
    import hashlib
    import json

    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _fmt(x) -> str:
    return f"{x:g}" if isinstance(x, (int, float)) else str(x)


# -- locating keys in the text (tomllib gives positions only for syntax errors) -------
_HEADER_RE = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-]+)\s*\]\]?")
_KEY_RE = re.compile(r"^\s*([A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')\s*=")


class _Locator:
    """Line numbers of tables and keys, e.g. ``("factor", 1, "low") -> 23``."""

    def __init__(self, text: str):
        self.lines: dict[tuple, int] = {}
        table: tuple = ()
        counts: dict[str, int] = {}
        for number, line in enumerate(text.splitlines(), start=1):
            header = _HEADER_RE.match(line)
            if header:
                name = header.group(2)
                if header.group(1) == "[[":
                    counts[name] = counts.get(name, -1) + 1
                    table = (name, counts[name])
                else:
                    table = (name,)
                self.lines.setdefault(table, number)
                continue
            key = _KEY_RE.match(line)
            if key:
                self.lines.setdefault(table + (key.group(1).strip("\"'"),), number)

    def line(self, *where) -> int | None:
        while where:
            if where in self.lines:
                return self.lines[where]
            where = where[:-1]
        return None


class _Checker:
    """Builds errors that name the file, the line and the key."""

    def __init__(self, path: Path, text: str):
        self.path = path
        self.loc = _Locator(text)

    def fail(self, where: tuple, message: str) -> NoReturn:
        line = self.loc.line(*where)
        table = _table_label(where)
        prefix = f"{self.path}:{line}" if line else f"{self.path}"
        raise UserError(f"{prefix}: {table}{message}")

    def unknown_keys(self, table: Mapping, known: set, where: tuple) -> None:
        for key in table:
            if key not in known:
                self.fail(where + (key,),
                          f"unknown key {key!r} (known keys: {', '.join(sorted(known))})")


def _table_label(where: tuple) -> str:
    if not where:
        return ""
    if len(where) >= 2 and isinstance(where[1], int):
        return f"[[{where[0]}]] #{where[1] + 1}: "
    return f"[{where[0]}]: "


def _number(ck: _Checker, value, where: tuple, key: str, *, integer=False, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        ck.fail(where + (key,), f"{key} = {value!r} is not a number")
    if not math.isfinite(value):
        ck.fail(where + (key,), f"{key} = {value!r} is not a finite number")
    if integer and int(value) != value:
        ck.fail(where + (key,), f"{key} = {value!r} must be a whole number")
    if positive and value <= 0:
        ck.fail(where + (key,), f"{key} = {value!r} must be above 0")
    return int(value) if integer else float(value)


def _string(ck: _Checker, value, where: tuple, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        ck.fail(where + (key,), f"{key} = {value!r} must be a non-empty string")
    return value.strip()


def _identifier(ck: _Checker, value, where: tuple, key: str, what: str) -> str:
    value = _string(ck, value, where, key)
    try:
        return check_name(value, what)
    except UserError as exc:
        ck.fail(where + (key,), str(exc))


def load_study(path, *, device_parameters=None, allow_modules=(), import_device: bool = True,
               max_runs: int | None = None) -> Study:
    """Read and validate a study file: everything it says, before the first run.

    ``device_parameters`` (optional) is a callable ``device_spec -> set | None``
    returning the names a device accepts, used to refuse a factor or a fixed key that
    sets no device parameter; by default the device registry is asked.
    ``allow_modules``: modules the user allows as devices (``--allow-module``).
    ``import_device=False`` (status, report) checks the device's name only and never
    imports it. ``max_runs`` raises the run limit (default ``MAX_RUNS``).
    """
    path = Path(path)
    try:
        raw_bytes = path.read_bytes()
    except FileNotFoundError:
        raise UserError(f"study file {path} does not exist") from None
    except OSError as exc:
        raise UserError(f"study file {path} cannot be read: {exc.strerror}") from None
    try:
        text = raw_bytes.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise UserError(f"{path}: not a UTF-8 text file (byte {exc.start}); is it a study file?") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # tomllib's message carries the position: "... (at line 7, column 12)".
        raise UserError(f"{path}: not valid TOML, the file is corrupt or half-written: {exc}") from None
    ck = _Checker(path, text)
    ck.unknown_keys(doc, _TOP_KEYS, ())
    if "study" not in doc or not isinstance(doc["study"], dict):
        ck.fail((), "no [study] table: a study file starts with [study] name = ..., seed = ... "
                "(see docs/studies.md); is the file half-written?")
    meta = doc["study"]
    ck.unknown_keys(meta, _STUDY_KEYS, ("study",))
    where = ("study",)
    name = _identifier(ck, meta.get("name", path.stem), where, "name", "study")
    device = meta.get("device")
    data = meta.get("data")
    if device is None and data is None:
        ck.fail(where, "needs device = \"winnower\" | \"screen\" | \"package.module:function\" "
                "or data = \"file.csv\" (measured runs)")
    if device is not None and data is not None:
        ck.fail(where + ("data",), "give device or data, not both")
    if device is not None:
        device = _string(ck, device, where, "device")
    data_path = None
    if data is not None:
        data_path = (path.parent / _string(ck, data, where, "data")).resolve()
        if not data_path.is_file():
            ck.fail(where + ("data",), f"data file {data_path} does not exist")
    if "seed" not in meta and device is not None:
        ck.fail(where, "needs seed = <integer>: the seed fixes the plan's run order and every run")
    seed = _number(ck, meta.get("seed", 0), where, "seed", integer=True)
    if seed < 0:
        ck.fail(where + ("seed",), f"seed = {seed} must be 0 or more")
    replicates = _number(ck, meta.get("replicates", 1), where, "replicates", integer=True, positive=True)
    repetitions = _number(ck, meta.get("repetitions", 1), where, "repetitions", integer=True,
                          positive=True)
    if repetitions > 1 and device is None:
        ck.fail(where + ("repetitions",), "repetitions needs a device: measured data already "
                "holds its runs (give the mean per point, or every repetition as a row)")
    limit = MAX_RUNS if max_runs is None else max_runs
    for key, value in (("replicates", replicates), ("repetitions", repetitions)):
        if value > limit:
            ck.fail(where + (key,), f"{key} = {value} asks for more than {limit} runs "
                    "(raise the limit with --max-runs N if you mean it)")
    model = _string(ck, meta.get("model", "quadratic"), where, "model")
    reduce = meta.get("reduce", False)
    if not isinstance(reduce, bool):
        ck.fail(where + ("reduce",), f"reduce = {reduce!r} must be true or false")
    alpha_out = _number(ck, meta.get("alpha_out", 0.1), where, "alpha_out", positive=True)
    if alpha_out >= 1:
        ck.fail(where + ("alpha_out",), f"alpha_out = {alpha_out:g} must be below 1")
    transform = meta.get("transform")
    if transform is not None:
        transform = _string(ck, transform, where, "transform")
    block = meta.get("block")
    if block is not None:
        block = _identifier(ck, block, where, "block", "block column")
    timeout = meta.get("timeout")
    if timeout is not None:
        timeout = _number(ck, timeout, where, "timeout", positive=True)
    description = meta.get("description", "")
    if not isinstance(description, str):
        ck.fail(where + ("description",), "description must be a string")

    design, design_options = _design(ck, doc, simulated=device is not None)
    _check_center(ck, design_options, limit)
    factors = _factors(ck, doc, simulated=device is not None)
    fixed = _fixed(ck, doc, factors, simulated=device is not None)
    responses = _responses(ck, doc)
    _check_names(ck, factors, responses)
    _check_model(ck, model, transform, factors)
    target = None
    if device is not None:
        target = _check_device(ck, device, factors, fixed, device_parameters, allow_modules,
                               import_device)
    return Study(name=name, path=path, description=description, device=device,
                 data=data_path, design=design, design_options=design_options,
                 factors=factors, fixed=fixed, responses=responses, seed=seed,
                 replicates=replicates, repetitions=repetitions, model=model, reduce=reduce,
                 alpha_out=alpha_out, transform=transform, block=block, timeout=timeout,
                 device_target=target)


def _check_center(ck: _Checker, options, limit: int) -> None:
    center = options.get("center")
    for value in center if isinstance(center, list) else [center]:
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value > limit:
            ck.fail(("design", "center"), f"center = {value:g} asks for more than {limit} runs "
                    "(raise the limit with --max-runs N if you mean it)")


def _check_names(ck: _Checker, factors, responses) -> None:
    for i, sf in enumerate(factors):
        reason = reserved_reason(sf.name)
        if reason:
            ck.fail(("factor", i, "name"), f"factor name {_reserved_message(reason)}")
    names = {sf.name for sf in factors}
    for i, r in enumerate(responses):
        reason = reserved_reason(r.name)
        if reason:
            ck.fail(("response", i, "name"), f"response name {_reserved_message(reason)}")
        if r.name in names:
            ck.fail(("response", i, "name"), f"response {r.name!r} is also a factor's name")


def _check_model(ck: _Checker, model: str, transform, factors) -> None:
    """A typo in the model or the transform is found now, not after every run."""
    from doe.terms import normalise_model, resolve_model
    from doe.transforms import parse_transform

    names = [sf.name for sf in factors]
    single = "," not in model and not any(c in model for c in ":^*") and model.strip() not in names
    if model.strip().lower() != "auto":
        try:
            if single:  # a word, not a term: it must be a model name
                normalise_model(model)
            resolve_model(model, names)
        except UserError as exc:
            ck.fail(("study", "model"), f"model = {model!r}: {exc}, or auto (terms use the factor "
                    f"names: {', '.join(names)})")
    if transform is not None:
        try:
            parse_transform(transform)
        except UserError as exc:
            ck.fail(("study", "transform"), str(exc))


def _design(ck: _Checker, doc, simulated: bool):
    table = doc.get("design")
    if table is None:
        if simulated:
            ck.fail((), "no [design] table: give [design] type = \"bbd\" (or ccd, ofat, ...)")
        return None, {}
    if not isinstance(table, dict):
        ck.fail(("design",), "design must be a table: [design]")
    if "plan" in table:  # a plan made elsewhere (doe design -o plan.csv, a spreadsheet)
        extra = sorted(set(table) - {"plan"})
        if extra:
            ck.fail(("design", extra[0]), f"{extra[0]!r} does not go with plan = ...: the plan file "
                    "already fixes the runs")
        plan = (ck.path.parent / _string(ck, table["plan"], ("design",), "plan")).resolve()
        if not plan.is_file():
            ck.fail(("design", "plan"), f"plan file {plan} does not exist")
        return "file", {"plan": plan}
    if "type" not in table:
        ck.fail(("design",), "needs type = \"bbd\" | \"ccd\" | \"ofat\" | ... (as in doe design), "
                "or plan = \"plan.csv\"")
    design = _string(ck, table["type"], ("design",), "type").lower()
    if design == "file":
        ck.fail(("design", "type"), "type = \"file\": give plan = \"plan.csv\" instead")
    from doe.designs import DESIGNS

    if design not in DESIGNS:
        ck.fail(("design", "type"), f"type = {design!r} is not a design: use one of {', '.join(DESIGNS)}")
    options = {k: v for k, v in table.items() if k not in _DESIGN_KEYS_FIXED}
    allowed = set(DESIGNS[design].options) | {"center", "blocks"}  # make_plan takes both for all
    for key in options:
        if key not in allowed:
            ck.fail(("design", key), f"unknown key {key!r} for design {design} "
                    f"(known keys: {', '.join(sorted(allowed | {'type'}))})")
    return design, options


def _factors(ck: _Checker, doc, simulated: bool) -> tuple[StudyFactor, ...]:
    rows = doc.get("factor")
    if not isinstance(rows, list) or not rows:
        ck.fail((), "no [[factor]] tables: give one [[factor]] per factor with name, low, high, parameter")
    out = []
    for i, row in enumerate(rows):
        where = ("factor", i)
        if not isinstance(row, dict):
            ck.fail(where, "must be a table")
        ck.unknown_keys(row, _FACTOR_KEYS, where)
        if "name" not in row:
            ck.fail(where, "needs name = \"...\"")
        name = _identifier(ck, row["name"], where, "name", "factor")
        unit = row.get("unit", "")
        if not isinstance(unit, str):
            ck.fail(where + ("unit",), f"unit = {unit!r} must be a string")
        try:
            if "levels" in row:
                if "low" in row or "high" in row:
                    ck.fail(where + ("levels",), "give levels or low/high, not both")
                levels = row["levels"]
                if not isinstance(levels, list) or len(levels) < 2:
                    ck.fail(where + ("levels",), f"levels = {levels!r} must be a list of 2 or more levels")
                if not all(isinstance(v, str) for v in levels):
                    for v in levels:
                        _number(ck, v, where, "levels")
                factor = Factor.from_levels(name, levels, unit=unit)
            else:
                for key in ("low", "high"):
                    if key not in row:
                        ck.fail(where, f"factor {name}: needs low and high (actual values at coded -1 "
                                "and +1) or levels")
                low = _number(ck, row["low"], where, "low")
                high = _number(ck, row["high"], where, "high")
                if not low < high:
                    ck.fail(where + ("low",), f"factor {name}: low ({low:g}) must be below high ({high:g})")
                factor = Factor(name=name, low=low, high=high, unit=unit)
        except UserError as exc:
            if str(exc).startswith(str(ck.path)):
                raise
            ck.fail(where + ("name",), str(exc))
        if simulated:
            if "parameter" not in row:
                ck.fail(where, f"factor {name} is mapped to no device parameter: "
                        "add parameter = \"<device parameter>\"")
            parameter = _identifier(ck, row["parameter"], where, "parameter", "device parameter")
        else:
            parameter = row.get("parameter", name)
        out.append(StudyFactor(factor=factor, parameter=parameter))
    try:
        check_unique([sf.factor for sf in out])
    except UserError as exc:
        ck.fail(("factor",), str(exc))
    seen: dict[str, str] = {}
    for i, sf in enumerate(out):
        if sf.parameter in seen:
            ck.fail(("factor", i, "parameter"),
                    f"factors {seen[sf.parameter]} and {sf.name} both set device parameter {sf.parameter!r}")
        seen[sf.parameter] = sf.name
    return tuple(out)


def _fixed(ck: _Checker, doc, factors, simulated: bool) -> dict:
    table = doc.get("fixed", {})
    if not isinstance(table, dict):
        ck.fail(("fixed",), "fixed must be a table: [fixed]")
    if table and not simulated:
        ck.fail(("fixed",), "a measured-data study (data = ...) has no device parameters to fix")
    by_parameter = {sf.parameter: sf.name for sf in factors}
    for key, value in table.items():
        if key in by_parameter:
            ck.fail(("fixed", key), f"device parameter {key!r} is set by factor {by_parameter[key]}; "
                    "remove it from [fixed]")
        if not isinstance(value, (bool, int, float, str, list)):
            ck.fail(("fixed", key), f"{key} = {value!r}: a fixed parameter is a number, string, "
                    "boolean or list")
        if isinstance(value, float) and not math.isfinite(value):
            ck.fail(("fixed", key), f"{key} = {value!r} is not a finite number")
    return dict(table)


def _responses(ck: _Checker, doc) -> tuple[Response, ...]:
    rows = doc.get("response")
    if not isinstance(rows, list) or not rows:
        ck.fail((), "no [[response]] tables: give one [[response]] per response with name and goal")
    out = []
    for i, row in enumerate(rows):
        where = ("response", i)
        if not isinstance(row, dict):
            ck.fail(where, "must be a table")
        ck.unknown_keys(row, _RESPONSE_KEYS, where)
        if "name" not in row:
            ck.fail(where, "needs name = \"...\"")
        name = _identifier(ck, row["name"], where, "name", "response")
        goal = _string(ck, row.get("goal", "none"), where, "goal").lower()
        if goal not in GOALS:
            ck.fail(where + ("goal",), f"goal = {goal!r} is not one of {', '.join(GOALS)}")
        low = _number(ck, row["low"], where, "low") if "low" in row else None
        high = _number(ck, row["high"], where, "high") if "high" in row else None
        target = _number(ck, row["target"], where, "target") if "target" in row else None
        if low is not None and high is not None and not low < high:
            ck.fail(where + ("low",), f"response {name}: low ({low:g}) must be below high ({high:g})")
        if goal in ("target", "range") and (low is None or high is None):
            ck.fail(where + ("goal",), f"response {name}: goal {goal} needs low and high limits")
        if goal == "target":
            if target is None:
                ck.fail(where + ("goal",), f"response {name}: goal target needs target = <value>")
            if not low < target < high:
                ck.fail(where + ("target",), f"response {name}: target {target:g} lies outside "
                        f"its limits [{low:g}, {high:g}]")
        elif target is not None:
            ck.fail(where + ("target",), f"response {name}: target is only used with goal = \"target\"")
        weight = _number(ck, row.get("weight", 1.0), where, "weight", positive=True)
        if not 0.1 <= weight <= 10:
            ck.fail(where + ("weight",), f"response {name}: weight {weight:g} must lie in [0.1, 10]")
        importance = _number(ck, row.get("importance", 3), where, "importance", integer=True)
        if not 1 <= importance <= 5:
            ck.fail(where + ("importance",), f"response {name}: importance {importance} must be 1 to 5")
        unit = row.get("unit", "")
        if not isinstance(unit, str):
            ck.fail(where + ("unit",), f"unit = {unit!r} must be a string")
        bounds = row.get("bounds")
        if bounds is not None:
            if not isinstance(bounds, list) or len(bounds) != 2:
                ck.fail(where + ("bounds",), f"bounds = {bounds!r} must be [LOW, HIGH], e.g. [0, 100]")
            bounds = tuple(_number(ck, b, where, "bounds") for b in bounds)
            if not bounds[0] < bounds[1]:
                ck.fail(where + ("bounds",), f"response {name}: bounds {list(bounds)} must rise")
        out.append(Response(name=name, goal=goal, low=low, high=high, target=target,
                            weight=weight, importance=importance, unit=unit, bounds=bounds))
    names = [r.name for r in out]
    for i, n in enumerate(names):
        if n in names[:i]:
            ck.fail(("response", i, "name"), f"response {n!r} is given twice")
    return tuple(out)


def _check_device(ck: _Checker, device: str, factors, fixed, device_parameters, allow_modules,
                  import_device: bool) -> str | None:
    """The device's ``package.module:function`` once it is allowed (None: not imported)."""
    from experiments.devices import device_parameter_names, entry_point

    try:
        target = entry_point(device, allow_modules, require_allowed=import_device)
        if not import_device:
            return None
        known = (device_parameters(device) if device_parameters is not None
                 else device_parameter_names(device, allow_modules))
    except UserError as exc:
        ck.fail(("study", "device"), str(exc))
    if known is None:  # the device does not declare its parameters: nothing to check
        return target
    known = set(known) | {"preset"}  # every device takes a preset (quick / full)
    for i, sf in enumerate(factors):
        if sf.parameter not in known:
            ck.fail(("factor", i, "parameter"),
                    f"factor {sf.name} is mapped to {sf.parameter!r}, which is no parameter of "
                    f"device {device} (its parameters: {', '.join(sorted(known))})")
    for key in fixed:
        if key not in known:
            ck.fail(("fixed", key), f"{key!r} is no parameter of device {device} "
                    f"(its parameters: {', '.join(sorted(known))})")
    return target
