"""The `doe` command: the one composition root of the toolkit.

Only this package imports every layer; nothing in ``doe``, ``experiments``, ``simcore`` or
``reports`` imports it.
User errors become one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from doe.errors import UserError
from graindoe.commands import COMMAND_MODULES


def _user_error_types() -> tuple:
    types: list[type[Exception]] = [UserError]
    try:  # simcore has its own input-error type (it must not import doe)
        from simcore.errors import SimcoreInputError

        types.append(SimcoreInputError)
    except ImportError:
        pass
    return tuple(types)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="doe",
        description="Design, run, analyse and optimise response-surface studies of grain-cleaning machines.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = _Subcommands(parser.add_subparsers(dest="command", metavar="COMMAND"))
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"graindoe.commands.{name}")
        module.register(sub)
    return parser


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("graindoe")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "(not installed)"


class _Subcommands:
    """The subparsers action, with each command's one-line help as the description of its
    own ``--help`` page when the command module gives none."""

    def __init__(self, action):
        self._action = action

    def add_parser(self, name, **kwargs):
        if kwargs.get("help") and not kwargs.get("description"):
            text = kwargs["help"]
            kwargs["description"] = text[0].upper() + text[1:] + ("" if text.endswith(".") else ".")
        return self._action.add_parser(name, **kwargs)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        result = args.func(args)
    except _user_error_types() as exc:
        print(f"doe {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
