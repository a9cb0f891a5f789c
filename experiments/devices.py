"""The device registry: a study's ``device`` names a simulator.

A device is a function ``simulate(params: Mapping, seed: int) -> dict[str, float]``
(named parameters in, named responses out). A study file is data, so it may only name
a device that is registered:

- the built-in ones: ``winnower``, ``screen``, ``shoe`` (the simcore models) and
  ``toy`` (``experiments.toy:simulate``, a known surface for tests and examples);
- a device an installed package declares under the entry-point group
  ``graindoe.devices`` (``[project.entry-points."graindoe.devices"]`` in its
  pyproject.toml: ``mydevice = "mypackage.sim:simulate"``), named by its entry-point
  name or its ``package.module:function`` target;
- ``package.module:function`` of a module the user allows for one command with
  ``--allow-module package.module`` (the module, or a package above it).

Standard-library and built-in modules are never devices (``subprocess:call`` would run
a shell command from a study file). Nothing is imported until a command needs to
simulate: ``doe status`` and ``doe report`` of a finished study never import a device.

A device may declare the parameter names it accepts, so that a study which maps a
factor to a parameter the device does not have is refused on load: a ``parameters``
attribute on the function, or a module-level ``PARAMETERS`` (names or a mapping) or
``DEFAULTS`` mapping. Devices that declare nothing are not checked.

A device module may also offer ``render_png(params, path, seed) -> path``: a picture of
one run (particles coloured by species) that the study's report shows.
"""

from __future__ import annotations

import importlib
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from functools import cache
from importlib import metadata

from doe.errors import UserError

ENTRY_POINT_GROUP = "graindoe.devices"

REGISTRY: Mapping[str, str] = {
    "winnower": "simcore.devices.winnower:simulate",
    "screen": "simcore.devices.screen:simulate",
    "shoe": "simcore.devices.shoe:simulate",
    "aspirator": "simcore.devices.aspirator:simulate",
    "toy": "experiments.toy:simulate",
}

_ENTRY_RE = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")
_MODULE_RE = re.compile(r"^[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")


def registered() -> dict[str, str]:
    """Every registered device: name -> ``package.module:function``."""
    out = dict(REGISTRY)
    try:
        points = list(metadata.entry_points(group=ENTRY_POINT_GROUP))
    except Exception:  # a broken installed distribution must not stop the built-in devices
        points = []
    for ep in points:
        if ep.name not in out and _ENTRY_RE.match(ep.value.replace(" ", "")):
            out[ep.name] = ep.value.replace(" ", "")
    return out


def _is_stdlib(module: str) -> bool:
    top = module.split(".")[0]
    return top in sys.stdlib_module_names or top in sys.builtin_module_names


def check_allow_modules(modules: Sequence[str]) -> tuple[str, ...]:
    """Validate ``--allow-module`` values (dotted module names, no stdlib)."""
    out = []
    for module in modules:
        if not _MODULE_RE.match(module):
            raise UserError(f"--allow-module {module!r}: give a module name such as mypackage.sim")
        if _is_stdlib(module):
            raise UserError(f"--allow-module {module}: a standard-library module is never a device")
        out.append(module)
    return tuple(out)


def entry_point(spec: str, allow_modules: Sequence[str] = (), *, require_allowed: bool = True) -> str:
    """``package.module:function`` of a device, refused unless it is registered or allowed.

    ``require_allowed=False`` checks only the form and the stdlib rule (for commands that
    read a finished study and never import its device).
    """
    known = registered()
    if spec in known:
        return known[spec]
    if not _ENTRY_RE.match(spec):
        raise UserError(
            f"device {spec!r} is neither a registered device ({', '.join(sorted(known))}) nor "
            "package.module:function")
    module = spec.partition(":")[0]
    if _is_stdlib(module):
        raise UserError(f"device {spec!r}: module {module} is part of Python's standard library, "
                        "never a device")
    if not require_allowed or spec in known.values():
        return spec
    if any(module == m or module.startswith(m + ".") for m in allow_modules):
        return spec
    raise UserError(
        f"device {spec!r} is not registered, and a study file may not run code of its own: "
        f"register it under the entry-point group {ENTRY_POINT_GROUP} of your package, or allow "
        f"it for this command with --allow-module {module} (registered devices: "
        f"{', '.join(sorted(known))})")


@cache
def load_target(target: str) -> Callable:
    """Import the simulate function ``package.module:function`` (cached per process)."""
    module_name, _, func_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise UserError(f"device {target!r}: module {module_name!r} cannot be imported ({exc}); "
                        "install it or put it on PYTHONPATH") from None
    except Exception as exc:  # the module itself fails on import (ImportError inside it, a bug)
        raise UserError(f"device {target!r}: importing module {module_name} failed: "
                        f"{type(exc).__name__}: {exc}") from None
    func = getattr(module, func_name, None)
    if not callable(func):
        raise UserError(f"device {target!r}: module {module_name} has no function {func_name!r}")
    return func


def load_device(spec: str, allow_modules: Sequence[str] = ()) -> Callable:
    """The simulate function of a registered (or allowed) device."""
    return load_target(entry_point(spec, allow_modules))


def device_parameter_names(spec: str, allow_modules: Sequence[str] = ()) -> set[str] | None:
    """The parameter names a device declares, or None when it declares none."""
    target = entry_point(spec, allow_modules)
    func = load_target(target)
    declared = getattr(func, "parameters", None)
    if declared is None:
        module = sys.modules[target.partition(":")[0]]
        declared = getattr(module, "PARAMETERS", None)
        if declared is None:
            declared = getattr(module, "DEFAULTS", None)
    if declared is None:
        return None
    if callable(declared):
        declared = declared()
    return set(declared)


def render_run_png(target: str, params: Mapping, seed: int, path) -> str | None:
    """Draw one run with the device module's ``render_png``; None when it has none.

    ``target`` is the ``package.module:function`` the study's runs use (already allowed).
    """
    load_target(target)
    module = sys.modules[target.partition(":")[0]]
    render = getattr(module, "render_png", None)
    if not callable(render):
        return None
    return str(render(dict(params), str(path), seed))
