"""The parameter tables of simcore/devices/README.md, generated from the declarations:
``python -m simcore.devices.docs`` prints them, ``--write`` replaces each device's block
(between ``<!-- parameters:NAME ... -->`` and ``<!-- /parameters:NAME -->``) in the README."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import re

import simcore.devices
from simcore.devices.base import Device, parameter_table

README = os.path.join(os.path.dirname(simcore.devices.__file__), "README.md")


def devices() -> dict[str, Device]:
    """Every module of simcore.devices that declares a ``DEVICE``, by device name."""
    out = {}
    for info in pkgutil.iter_modules(simcore.devices.__path__):
        module = importlib.import_module(f"simcore.devices.{info.name}")
        dev = getattr(module, "DEVICE", None)
        if isinstance(dev, Device):
            out[dev.name] = dev
    return out


def block_pattern(name: str) -> re.Pattern:
    return re.compile(rf"<!-- parameters:{re.escape(name)} .*?<!-- /parameters:{re.escape(name)} -->", re.S)


def update(text: str) -> str:
    """The README text with every device's block regenerated (blocks not yet there are left out)."""
    for name, dev in devices().items():
        text = _replace_block(text, name, parameter_table(dev.params))
    return text


def _replace_block(text: str, name: str, table: str) -> str:
    # a function, not a replacement string: the table's backslashes (escaped pipes) stay as written
    return block_pattern(name).sub(lambda _m: table, text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m simcore.devices.docs", description=__doc__)
    ap.add_argument("--write", action="store_true", help="rewrite the blocks in simcore/devices/README.md")
    args = ap.parse_args(argv)
    if not args.write:
        for dev in devices().values():
            print(parameter_table(dev.params), end="\n\n")
        return 0
    with open(README, encoding="utf-8") as fh:
        text = fh.read()
    with open(README, "w", encoding="utf-8") as fh:
        fh.write(update(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
