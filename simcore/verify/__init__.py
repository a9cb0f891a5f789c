"""Verification of the engine against theory: ``python -m simcore.verify [--json] [--quick] [--only ...]``.

Cases come in groups. A group is a module with ``cases(quick: bool) -> list[Case]``
(``Case`` from ``simcore.verify.base``), listed by module name in ``GROUPS`` and imported
only when run, so a package adds its group by adding its module name here without
``simcore.verify`` importing it. A listed module that is not installed is skipped (said
in the table). ``--quick`` is passed to every group (each decides what it leaves out).
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

from simcore.verify.base import Case, format_table, relative_case  # noqa: F401  (the public names)
from simcore.verify.contact import HERTZ_TC, hertz_theory  # noqa: F401

GROUPS = {
    "contact": "simcore.verify.contact",
    "clumps": "simcore.verify.clumps",
    "discharge": "simcore.verify.discharge",
    "screen": "simcore.verify.screen",
    "fluid": "simcore.fluid.verify",
    "shoe": "simcore.verify.shoe",
}


def _load(module_name):
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module_name.startswith(exc.name):
            return None  # the group's package is not there (yet): skipped, not an error
        raise


def run_all(names=None, quick: bool = False, log=None) -> list[Case]:
    """Cases of the groups in ``names`` (all when None). A name may also be one case
    function of the contact group (e.g. ``rolling``, ``oblique``)."""
    from simcore.verify import contact

    names = list(names) if names else list(GROUPS)
    unknown = [n for n in names if n not in GROUPS and n not in contact.CASES]
    if unknown:
        raise ValueError(f"unknown verification group(s) {unknown}; groups: {list(GROUPS)}, "
                         f"contact cases: {list(contact.CASES)}")
    out = []
    sub = [n for n in names if n in contact.CASES and n not in GROUPS]
    if sub:
        out.extend(contact.cases(quick, only=sub))
    for name in names:
        if name not in GROUPS:
            continue
        mod = _load(GROUPS[name])
        if mod is None:
            if log is not None:
                log(f"group {name}: module {GROUPS[name]} not installed, skipped")
            continue
        out.extend(mod.cases(quick))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m simcore.verify", description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true", help='print {"cases": [...]} instead of a table')
    ap.add_argument("--quick", action="store_true", help="the coarse version of every group (minutes, not tens)")
    ap.add_argument("--only", nargs="*", help=f"groups to run ({', '.join(GROUPS)}) or contact cases, e.g. oblique")
    args = ap.parse_args(argv)
    try:
        cases = run_all(args.only, args.quick, log=None if args.json else print)
    except ValueError as exc:
        print(f"python -m simcore.verify: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"cases": [c.to_dict() for c in cases]}, indent=1))
    else:
        print(format_table(cases))
    return 0 if all(c.passed for c in cases) else 1
