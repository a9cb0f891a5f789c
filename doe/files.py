"""Writing output files all or nothing: the one atomic-write helper of the toolkit.

A file is written to a temporary name in its own folder, then renamed over the
target, so a reader never sees half a file and a crash leaves the old one. Only a
regular file (or a missing one) is ever replaced: a character device such as
``/dev/null`` or ``/dev/stdout`` is written through, and a folder, FIFO, socket or
block device is refused. New files get the mode the user's umask gives (mkstemp's
0600 would hide every output from the user's group); a replaced file keeps its mode.
Every failure is one :class:`doe.errors.UserError` naming the path.

``simcore`` keeps its own small copy (``simcore/io/vtk.py``) because it must not import
``doe``.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

from doe.errors import UserError


def _umask() -> int:
    mask = os.umask(0o022)  # the only portable way to read it is to set it
    os.umask(mask)
    return mask


def _target_kind(path: Path) -> str:
    """``missing``, ``file``, ``chardev`` or a word for what may not be replaced."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "missing"
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror}") from None
    if stat.S_ISREG(mode):
        return "file"
    if stat.S_ISCHR(mode):
        return "chardev"
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a block device"


def _check_target(path: Path, make_parents: bool, what: str) -> str:
    kind = _target_kind(path)
    if kind not in ("missing", "file", "chardev"):
        raise UserError(f"{what} {path} is {kind}, not a file: give a file name")
    folder = path.parent
    if kind != "chardev" and not folder.is_dir():
        if make_parents and not folder.exists():
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise UserError(f"cannot create folder {folder} for {path}: {exc.strerror}") from None
        else:
            raise UserError(f"{what} {path}: folder {folder} does not exist; create it first")
    return kind


def _stage(path: Path, data: bytes) -> str:
    """Write ``data`` to a temporary file beside ``path``; its name."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise UserError(f"cannot write {path}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            mode = stat.S_IMODE(os.stat(path).st_mode)
        except FileNotFoundError:
            mode = 0o666 & ~_umask()
        os.chmod(tmp, mode)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise UserError(f"cannot write {path}: {exc.strerror}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


def _encode(content: str | bytes) -> bytes:
    return content.encode("utf-8") if isinstance(content, str) else bytes(content)


def write_atomic(path, content: str | bytes, *, make_parents: bool = False,
                 what: str = "output file") -> Path:
    """Write ``content`` (text as UTF-8, or bytes) to ``path`` all or nothing."""
    return write_atomic_group([(path, content)], make_parents=make_parents, what=what)[0]


def write_atomic_group(items: Iterable[tuple[str | os.PathLike[str], str | bytes]], *, make_parents: bool = False,
                       what: str = "output file") -> list[Path]:
    """Write several files that belong together (a plan and its JSON sidecar).

    Every file is staged before any is renamed, so a failure writes none of them; the
    first item is renamed last, so the main file never appears without its companions.
    """
    encoded = [(Path(p), _encode(c)) for p, c in items]
    kinds = [_check_target(p, make_parents, what) for p, _ in encoded]
    staged: list[tuple[Path, str]] = []
    try:
        for (path, data), kind in zip(encoded, kinds):
            if kind != "chardev":
                staged.append((path, _stage(path, data)))
        for (path, data), kind in zip(encoded, kinds):
            if kind == "chardev":
                try:
                    with open(path, "wb") as fh:
                        fh.write(data)
                except OSError as exc:
                    raise UserError(f"cannot write {path}: {exc.strerror}") from None
        for path, tmp in reversed(staged):
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise UserError(f"cannot write {path}: {exc.strerror}") from None
    finally:
        for _, tmp in staged:
            Path(tmp).unlink(missing_ok=True)
    return [p for p, _ in encoded]
