"""The device protocol: a device is a parameter declaration, a run function and a drawing.

Parameters are declared once, as fields of a frozen dataclass derived from
:class:`DeviceParams`, each made by :func:`number`, :func:`choice` or :func:`text` with
its unit, valid range, default, meaning and (optionally) its plan name and the factor
from the plan's unit to SI. From that one declaration follow

- validation (``DeviceParams.__post_init__``: type, finite, range, choices; then the
  device's own cross-checks in :meth:`DeviceParams.check`),
- the plan mapping (:meth:`DeviceParams.from_plan`: plan names in the sources' units ->
  SI fields, with one clear error per bad name or value),
- the documentation table (:func:`parameter_table`, pasted into simcore/devices/README.md
  by ``python -m simcore.devices.docs --write``; a test keeps the two equal).

A :class:`Device` ties the parameters to a run function and, optionally, a drawing, and
offers the module-level contract the study layer uses (experiments/devices.py):
``simulate(params, seed) -> dict`` of float responses, ``PARAMETERS`` (plan name ->
(field, factor to SI)) and ``render_png(params_or_result, path, seed) -> path``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Generic, Protocol, TypeVar

from simcore.devices._common import save_png
from simcore.errors import SimcoreInputError

_PLAN_UNITS = {("m", 1e-3): "mm", ("s", 1e-3): "ms", ("m/s", 1.0): "m/s"}


@dataclass(frozen=True)
class Param:
    """One declared parameter. kind: "number", "choice" or "text"; unit: SI unit of the
    field; low, high: valid range in SI; plan: the name a study uses (None: Python API
    only); scale: plan value x scale = SI value (numbers only: a choice or a text has no
    factor, plan_names gives None); plan_unit: the plan's unit; source: the range or value
    the source gives ("-" when it gives none)."""

    kind: str
    unit: str
    doc: str
    low: float = -math.inf
    high: float = math.inf
    plan: str | None = None
    scale: float = 1.0
    plan_unit: str = ""
    source: str = "-"
    choices: tuple = ()


def number(default: float, unit: str, low: float, high: float, doc: str, *, plan: str | None = None,
           scale: float = 1.0, plan_unit: str | None = None, source: str = "-"):
    """A numeric field in SI ``unit``, valid in [low, high]."""
    if plan_unit is None:
        plan_unit = unit if scale == 1.0 else _PLAN_UNITS.get((unit, scale))
        if plan_unit is None:
            raise ValueError(f"parameter {plan!r}: give plan_unit for unit {unit!r} at scale {scale!r}")
    meta = Param("number", unit, doc, float(low), float(high), plan, float(scale), plan_unit, source)
    return dataclasses.field(default=default, metadata={"param": meta})


def choice(default: str, choices: tuple, doc: str, *, plan: str | None = None, source: str = "-"):
    """A text field that must be one of ``choices``."""
    return dataclasses.field(default=default, metadata={"param": Param("choice", "", doc, plan=plan, source=source,
                                                                       choices=tuple(choices))})


def text(default: str, doc: str, *, plan: str | None = None):
    """A free text field (a file name)."""
    return dataclasses.field(default=default, metadata={"param": Param("text", "", doc, plan=plan)})


def _either(choices) -> str:
    quoted = [repr(c) for c in choices]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def _is_number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def declared(cls) -> list[tuple[str, Param, object]]:
    """(field name, Param, default) of every declared field of a DeviceParams class."""
    return [(f.name, f.metadata["param"], f.default) for f in dataclasses.fields(cls) if "param" in f.metadata]


P = TypeVar("P", bound="DeviceParams")


@dataclass(frozen=True)
class DeviceParams:
    """Base of a device's parameters: a frozen dataclass whose fields are declared with
    :func:`number`, :func:`choice` and :func:`text`. ``device`` names the device in
    messages; override :meth:`check` for rules that join several fields."""

    device: ClassVar[str] = "device"

    def __post_init__(self):
        for name, meta, _ in declared(type(self)):
            value = getattr(self, name)
            if meta.kind == "number":
                if not _is_number(value):
                    raise SimcoreInputError(f"{self.device} {name} must be a number ({meta.unit}), got {value!r}")
                if not meta.low <= value <= meta.high:
                    raise SimcoreInputError(
                        f"{self.device} {name} = {value!r} {meta.unit} is outside its range "
                        f"[{meta.low:g}, {meta.high:g}] {meta.unit}")
            elif meta.kind == "choice" and value not in meta.choices:
                raise SimcoreInputError(f"{self.device} {name} must be {_either(meta.choices)}, got {value!r}")
            elif meta.kind == "text" and not isinstance(value, str):
                raise SimcoreInputError(f"{self.device} {name} must be text, got {value!r}")
        self.check()

    def check(self) -> None:
        """Rules that join several fields; raise ``self.error(...)`` naming them."""

    def error(self, message: str) -> SimcoreInputError:
        """An input error whose message starts with the device's name."""
        return SimcoreInputError(f"{self.device} {message}")

    @classmethod
    def plan_names(cls) -> dict[str, tuple[str, float | None]]:
        """Plan name -> (field, factor to SI; None for text)."""
        return {m.plan: (name, m.scale if m.kind == "number" else None)
                for name, m, _ in declared(cls) if m.plan is not None}

    @classmethod
    def from_plan(cls: type[P], params: Mapping[str, float | str]) -> P:
        """The parameters from plan names (sources' units); unknown names, non-numbers and
        values out of range are refused with the plan name, value and unit."""
        by_plan = {m.plan: (name, m) for name, m, _ in declared(cls) if m.plan is not None}
        kwargs: dict[str, float | str] = {}
        for key, value in params.items():
            if key not in by_plan:
                raise SimcoreInputError(f"{cls.device} has no parameter {key!r}; known: {', '.join(sorted(by_plan))}")
            name, meta = by_plan[key]
            if meta.kind != "number":
                kwargs[name] = str(value)
                continue
            try:
                if isinstance(value, bool):
                    raise TypeError
                plain = float(value)
            except (TypeError, ValueError):
                raise SimcoreInputError(f"{cls.device} parameter {key!r} must be a number, got {value!r}") from None
            si = plain * meta.scale
            if math.isfinite(si) and not meta.low <= si <= meta.high:
                raise SimcoreInputError(
                    f"{cls.device} {key} = {plain!r} {meta.plan_unit} is outside its range "
                    f"[{meta.low / meta.scale:g}, {meta.high / meta.scale:g}] {meta.plan_unit}")
            kwargs[name] = si
        return cls(**kwargs)


def check_seed(device: str, seed) -> int:
    """A run's seed as an int; anything but a non-negative integer is refused."""
    import numpy as np

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise SimcoreInputError(f"{device} seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _cell(text_: str) -> str:
    return str(text_).replace("|", "\\|")


def _shown(meta: Param, value, scale: float) -> str:
    if meta.kind != "number":
        return f"`{value}`" if value != "" else "''"
    return f"{value / scale:g}"


def parameter_table(cls) -> str:
    """Markdown tables of a DeviceParams class: the plan names (units of the study file)
    and the fields only the Python API sets (SI)."""
    rows = declared(cls)
    out = [f"<!-- parameters:{cls.device} (generated by python -m simcore.devices.docs) -->",
           "| plan name | meaning | unit | default | valid range | source |", "| --- | --- | --- | --- | --- | --- |"]
    for _, m, default in rows:
        if m.plan is None:
            continue
        out.append(f"| `{m.plan}` | {_cell(m.doc)} | {_range_unit(m, True)} | {_shown(m, default, m.scale or 1.0)} "
                   f"| {_range(m, True)} | {_cell(m.source)} |")
    api = [(name, m, default) for name, m, default in rows if m.plan is None]
    if api:
        out += ["", f"Set only through `{cls.__name__}` (SI):", "",
                "| field | meaning | unit | default | valid range | source |", "| --- | --- | --- | --- | --- | --- |"]
        for name, m, default in api:
            out.append(f"| `{name}` | {_cell(m.doc)} | {_range_unit(m, False)} | {_shown(m, default, 1.0)} "
                       f"| {_range(m, False)} | {_cell(m.source)} |")
    out.append(f"<!-- /parameters:{cls.device} -->")
    return "\n".join(out)


def _range_unit(m: Param, plan: bool) -> str:
    if m.kind != "number":
        return "-"
    return _cell((m.plan_unit if plan else m.unit) or "-")


def _range(m: Param, plan: bool) -> str:
    if m.kind == "choice":
        return ", ".join(f"`{c}`" for c in m.choices)
    if m.kind == "text":
        return "file name"
    s = m.scale if plan else 1.0
    return f"{m.low / s:g} to {m.high / s:g}"


class DeviceResult(Protocol):
    """What a device's run returns: at least its named responses."""

    def responses(self) -> Mapping[str, float]: ...


class Device(Generic[P]):
    """A device: its parameters (a DeviceParams class), ``run(params, seed) -> result``
    (the result has ``responses() -> dict``) and optionally ``draw(result) -> figure``.

    A device module exposes ``simulate = DEVICE.simulate``, ``PARAMETERS =
    DEVICE.parameters`` and ``render_png = DEVICE.render_png``: the contract of
    experiments/devices.py.
    """

    def __init__(self, params: type[P], run: Callable[[P, int], DeviceResult],
                 draw: Callable[[Any], Any] | None = None, result_type: type | None = None,
                 render_run: Callable[[P, int], Any] | None = None):
        self.params = params
        self.name = params.device
        self.run = run
        self.draw = draw
        self.result_type = result_type
        self.render_run = render_run or run
        self.parameters = params.plan_names()
        self.simulate = Simulate(self)

    def coerce(self, params: P | Mapping[str, float | str] | None) -> P:
        """A params object from None (defaults), a params object or plan names."""
        if params is None:
            return self.params()
        if isinstance(params, self.params):
            return params
        if isinstance(params, DeviceParams):
            raise SimcoreInputError(f"{self.name} takes {self.params.__name__} or plan names, "
                                    f"got {type(params).__name__}")
        return self.params.from_plan(params)

    def render_png(self, result_or_params, path, seed: int = 0) -> str:
        """Draw one run (a result, or the params to run first) into ``path``, atomically."""
        if self.draw is None:
            raise SimcoreInputError(f"{self.name} has no drawing")
        res = result_or_params
        if self.result_type is None or not isinstance(res, self.result_type):
            res = self.render_run(self.coerce(res), check_seed(self.name, seed))
        return save_png(self.draw(res), path)


class Simulate:
    """A device's DOE entry point: ``simulate(params, seed)`` with plan names (sources'
    units) in and named float responses out; ``simulate.parameters`` lists the plan names."""

    def __init__(self, device: Device[Any]):
        self.device = device
        self.parameters = tuple(device.parameters)

    def __call__(self, params: Mapping[str, float | str], seed: int) -> dict[str, float]:
        dev = self.device
        p = dev.params.from_plan(params)
        return {k: float(v) for k, v in dev.run(p, check_seed(dev.name, seed)).responses().items()}


def figure(*args, **kwargs):
    """A matplotlib figure and axes on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(*args, **kwargs)
