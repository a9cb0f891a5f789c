"""The one place for Numba options, so every kernel of the engine is compiled alike.

- ``cache=True``: compiled kernels are written next to the sources (``__pycache__``), so
  a second process starts stepping in seconds, not after a recompile.
- ``fastmath``: only the flags that cannot hide a NaN or an infinity (no ``nnan``/``ninf``),
  because the driver detects a blow-up by looking for NaN; ``contract`` lets the compiler
  fuse multiply-adds, ``arcp``/``afn`` allow cheaper reciprocals and square roots.
  Reassociation is left out so that a sum is computed in the order written, which keeps
  Newton's third law exact between the two halves of a pair (see simcore.forces).
- ``error_model="numpy"``: a float division by zero gives inf/NaN (caught by the blow-up
  check) instead of a Python exception, which takes a branch out of every division.
- ``parallel``: only the per-particle loops (``prange``) of forces, integration and the
  neighbour build; every thread writes only its own particle's slot, so no atomics are
  needed and a run is bitwise the same on any number of threads.

``SIMCORE_FASTMATH=0`` in the environment turns fastmath off (for debugging).

The cache and code from other files
-----------------------------------
Numba keys a cached kernel by its own source file only (a hash of that file, the
function's bytecode and signature). A kernel that calls, or inlines, a kernel of another
file carries a copy of that code in its cache entry; after the other file changes (a
``git pull``), the caller's entry still matches and the old code runs (seen as old
behaviour, or a segfault when an argument layout changed). So every kernel made here is
cached by ``SourceTreeCache``: its stamp adds a hash of every module of its package that
its file imports, transitively (found by reading the import statements, not by importing),
and of the compile options above; a change in any of them invalidates the entry, and the
kernel is compiled again.
"""

from __future__ import annotations

import ast
import hashlib
import inspect
import os
import sys
import types
from functools import cache
from typing import Any, Literal

import numba
from numba import njit, prange  # noqa: F401  (re-exported for the kernels)
from numba.core.caching import FunctionCache, IndexDataCacheFile

FASTMATH: set[str] | Literal[False] = (
    {"contract", "arcp", "afn", "nsz"} if os.environ.get("SIMCORE_FASTMATH", "1") != "0" else False)

#: options for scalar helpers and serial kernels
KERNEL: dict[str, Any] = dict(cache=True, fastmath=FASTMATH, nogil=True, error_model="numpy")
#: options for the per-particle parallel loops
PARALLEL: dict[str, Any] = dict(cache=True, fastmath=FASTMATH, nogil=True, parallel=True, error_model="numpy")



def _module_file(name: str, root: str) -> str | None:
    """File of module ``name`` of the package rooted at directory ``root`` (the top-level
    package's folder), or None when it is not there."""
    parts = name.split(".")[1:]
    base = os.path.join(root, *parts)
    for path in (base + ".py", os.path.join(base, "__init__.py")):
        if os.path.isfile(path):
            return path
    return None


def _imported_names(path: str, package: str) -> set[str]:
    """Absolute module names that the file imports (``from a.b import c`` gives a.b and
    a.b.c, since c may be a module); relative imports resolved against ``package``."""
    with open(path, "rb") as fh:
        tree = ast.parse(fh.read(), path)
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names.add(mod)
            names.update(f"{mod}.{a.name}" for a in node.names)
    return names


@cache
def source_tree_hash(module: str, path: str) -> str:
    """sha256 over the files of ``module`` (at ``path``) and of every module of the same
    top-level package that it imports, transitively, in a fixed order."""
    top = module.split(".")[0]
    pkg = sys.modules.get(top)
    pkg_file = getattr(pkg, "__file__", None) if pkg is not None else None
    root = os.path.dirname(os.path.abspath(pkg_file)) if pkg_file and "." in module else None
    seen = {os.path.abspath(path): module}
    todo = [(module, os.path.abspath(path))]
    while todo and root is not None:
        name, file = todo.pop()
        is_pkg = os.path.basename(file) == "__init__.py"
        package = name if is_pkg else name.rpartition(".")[0]
        for dep in sorted(_imported_names(file, package)):
            if dep.split(".")[0] != top:
                continue
            dep_file = _module_file(dep, root)
            if dep_file is not None and os.path.abspath(dep_file) not in seen:
                seen[os.path.abspath(dep_file)] = dep
                todo.append((dep, os.path.abspath(dep_file)))
    digest = hashlib.sha256()
    for file in sorted(seen):
        digest.update(os.path.relpath(file, root or os.path.dirname(file)).encode())
        with open(file, "rb") as fh:
            digest.update(hashlib.sha256(fh.read()).digest())
    return digest.hexdigest()


class SourceTreeCache(FunctionCache):
    """Numba's function cache with a stamp that also covers the imported modules of the
    same package and the compile options (see the module docstring)."""

    def __init__(self, py_func, options=None, constants=None):
        super().__init__(py_func)
        deps = source_tree_hash(py_func.__module__, inspect.getfile(py_func))
        opts = {k: sorted(v) if isinstance(v, (set, frozenset)) else v for k, v in (options or {}).items()}
        stamp = (self._impl.locator.get_source_stamp(), deps, repr(sorted(opts.items())),
                 repr(sorted((constants or {}).items())))
        self._cache_file = IndexDataCacheFile(cache_path=self._cache_path, filename_base=self._impl.filename_base,
                                              source_stamp=stamp)


def jit(constants=None, **options):
    """``numba.njit(**options)`` whose ``cache=True`` is a ``SourceTreeCache`` (``constants``:
    the compile-time globals of a ``specialise``d body, part of the stamp)."""
    cache = options.pop("cache", False)

    def wrap(fn):
        dispatcher = njit(**options)(fn)
        if cache:
            dispatcher._cache = SourceTreeCache(dispatcher.py_func, options, constants)
        return dispatcher
    return wrap


kernel = jit(**KERNEL)
#: scalar laws called once per contact: inlined into the loop at Numba-IR level, because
#: calls between separately compiled (cached) functions are never inlined by LLVM
inline_kernel = jit(inline="always", **KERNEL)
parallel_kernel = jit(**PARALLEL)


def _variant(fn, suffix, options, constants=None):
    """A copy of the Python function ``fn`` named ``fn.__name__ + suffix``, compiled with
    ``options``; ``constants`` replace module globals of the same name in its body (Numba
    freezes globals at compile time, so a branch on one is folded away)."""
    glob = dict(fn.__globals__, **constants) if constants else fn.__globals__
    f = types.FunctionType(fn.__code__, glob, fn.__name__ + suffix, fn.__defaults__, fn.__closure__)
    f.__qualname__ = fn.__qualname__ + suffix
    f.__module__ = fn.__module__
    f.__doc__ = fn.__doc__
    return jit(constants, **options)(f)


def twins(fn):
    """(serial, parallel) kernels compiled from one Python body written with ``prange``
    (which is ``range`` in the serial one).

    Each variant is a distinct function object with its own qualified name: Numba's cache
    keys an entry by qualified name, line, signature and bytecode, not by the ``parallel``
    flag, so two dispatchers of one function would share one cache entry and a process
    could load the parallel machine code where it asked for the serial one."""
    return _variant(fn, "_serial", KERNEL), _variant(fn, "_parallel", PARALLEL)


def specialise(fn, suffix: str, **constants):
    """A serial kernel compiled from ``fn`` with the module globals ``constants`` (bools,
    numbers) frozen to the given values: a hot loop written once, with its branches on
    those flags resolved at compile time (a branch on a loop-invariant run-time flag inside
    the pair loop cost 7 % each, measured, as LLVM did not unswitch the loop). Each
    variant has its own name and cache entry, as ``twins``. Call it after the globals the
    body uses are defined (the variant sees a copy of the module's globals)."""
    return _variant(fn, suffix, KERNEL, constants)


def set_threads(threads: int | None) -> int:
    """Use ``threads`` Numba threads (None: all available); returns the number in use."""
    # numba.config sets NUMBA_NUM_THREADS through its globals(): invisible to numba's stubs
    most = int(vars(numba.config)["NUMBA_NUM_THREADS"])
    if threads is None:
        threads = most
    threads = max(1, min(int(threads), most))
    numba.set_num_threads(threads)
    return threads


def get_threads() -> int:
    return numba.get_num_threads()
