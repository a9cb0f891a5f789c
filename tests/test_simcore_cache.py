"""Numba's cache and code from other files (simcore._numba.SourceTreeCache).

Numba stamps a cached kernel with its own file only, so a kernel that inlines (or calls)
a kernel of another file kept running the old code after that file changed (a stale
cache after ``git pull``: old behaviour, or a segfault). Each test writes a tiny package
into a temporary folder, runs a kernel in a fresh process, edits the *other* file, and
runs it again in another fresh process: the result must follow the new source."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from simcore._numba import source_tree_hash

_HELPER = '''
from simcore._numba import inline_kernel, kernel


@inline_kernel
def shift(x):
    return x + {inlined}


@kernel
def scale(x):
    return x * {called}
'''

_MAIN = '''
from simcore._numba import kernel
from tinypkg.helper import scale, shift


@kernel
def combined(x):
    return scale(shift(x))
'''

_RUN = ("import tinypkg.main as m; r = m.combined(1.0); "
        "print(r, sum(m.combined.stats.cache_hits.values()))")


def _tree(tmp_path, inlined, called):
    pkg = tmp_path / "tinypkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "helper.py").write_text(_HELPER.format(inlined=inlined, called=called))
    (pkg / "main.py").write_text(_MAIN)


def _run(tmp_path):
    """(result, cache hits) of tinypkg.main.combined(1.0) in a fresh process."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), root]),
               NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", _RUN], env=env, capture_output=True, text=True, timeout=300,
                         cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    value, hits = out.stdout.split()
    return float(value), int(hits)


def test_a_changed_inlined_helper_in_another_file_is_recompiled(tmp_path):
    """(1 + a) * b, with a inlined from helper.py and b from a kernel it calls. With
    Numba's own stamp the third run printed the first run's 4.0 (stale, from the cache
    of main.py, which did not change): measured with Numba 0.68.1 before the fix."""
    _tree(tmp_path, "1.0", "2.0")
    assert _run(tmp_path) == (4.0, 0)       # compiled, written to the cache
    assert _run(tmp_path) == (4.0, 1)       # unchanged sources: loaded from the cache
    _tree(tmp_path, "2.0", "2.0")           # only the inlined helper changed
    assert _run(tmp_path)[0] == 6.0         # (1 + 2) * 2: the new code
    _tree(tmp_path, "2.0", "5.0")           # only the called kernel changed
    assert _run(tmp_path) == (15.0, 0)      # (1 + 2) * 5, compiled again, not loaded


def test_source_tree_hash_follows_imports_within_the_package_only(tmp_path, monkeypatch):
    """The stamp covers main.py and helper.py (imported), not an unrelated module of the
    package, nor numpy."""
    _tree(tmp_path, "1.0", "2.0")
    (tmp_path / "tinypkg" / "other.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import importlib

    importlib.invalidate_caches()
    pkg = importlib.import_module("tinypkg")
    main = str(tmp_path / "tinypkg" / "main.py")
    try:
        before = source_tree_hash.__wrapped__("tinypkg.main", main)
        (tmp_path / "tinypkg" / "other.py").write_text("X = 2\n")
        assert source_tree_hash.__wrapped__("tinypkg.main", main) == before
        (tmp_path / "tinypkg" / "helper.py").write_text(_HELPER.format(inlined="1.5", called="2.0"))
        assert source_tree_hash.__wrapped__("tinypkg.main", main) != before
    finally:
        sys.modules.pop("tinypkg", None)
    assert pkg is not None


@pytest.mark.parametrize("module", ["simcore.forces", "simcore.simulation"])
def test_engine_kernels_are_stamped_with_the_contact_law_sources(module):
    """A change to simcore/contact.py (inlined into the pair loop) must reach the kernels
    of forces.py and of the stepper in simulation.py."""
    import importlib

    mod = importlib.import_module(module)
    contact = os.path.join(os.path.dirname(mod.__file__), "contact.py")
    hashed = _files_in_hash(module, mod.__file__)
    assert contact in hashed


def _files_in_hash(module, path):
    """The files source_tree_hash reads for module (by recording open())."""
    import builtins

    seen = []
    real_open = builtins.open

    def spy(file, *a, **k):
        seen.append(os.path.abspath(str(file)))
        return real_open(file, *a, **k)

    builtins.open = spy
    try:
        source_tree_hash.__wrapped__(module, path)
    finally:
        builtins.open = real_open
    return set(seen)
