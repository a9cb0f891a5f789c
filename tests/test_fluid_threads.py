"""The air solver's parallel kernels against the serial ones, the symmetric pressure
matrix of a closed box, and the coupling's located cells and cell velocities against
the numpy expressions they replaced."""

import numpy as np
import pytest

from simcore._numba import get_threads, set_threads
from simcore.fluid import Domain, FlowSolver
from simcore.fluid.coupling import _cell_velocity, _locate
from simcore.fluid.grid import FLUID


def _jet(threads):
    B = 0.02
    d = Domain((0, -8 * B, 0), (24 * B, 8 * B, B), (96, 64, 1))
    d.inlet("x-", (10.0, 0, 0), lo=(0, -B / 2, 0), hi=(0, B / 2, B))
    d.side("x+", "outlet").side("y-", "outlet").side("y+", "outlet")
    return FlowSolver(d, turbulence="k_epsilon", threads=threads)


def test_parallel_steps_are_bitwise_the_serial_ones():
    before = get_threads()
    try:
        if set_threads(2) < 2:
            pytest.skip("Numba has one thread here")
        out = []
        for th in (1, 2):
            set_threads(th)
            s = _jet(th)
            assert s.parallel == (th == 2)
            assert not _jet(1).parallel   # serial unless asked
            dt = s.stable_dt(0.5)
            for _ in range(30):
                s._step(dt)
            out.append([q.copy() for q in s.q] + [s.p.copy(), s.turbulence.k.copy(), s.nu.copy()])
    finally:
        set_threads(before)
    for a, b in zip(*out):
        assert np.array_equal(a, b)
    assert np.abs(out[0][0]).max() > 1.0   # the jet moved


def test_closed_box_pressure_matrix_is_symmetric_and_projects():
    d = Domain((0, 0, 0), (1, 1, 1), (12, 10, 1), rho=1.0, mu=1e-2)
    d.side("y+", "wall", (1.0, 0.0, 0.0))
    s = FlowSolver(d)
    A = s.poisson.A
    assert s.poisson.singular
    assert abs(A - A.T).max() == 0.0
    dt = s.stable_dt(0.5)
    for _ in range(20):
        s._step(dt)
    assert s.max_divergence() < 1e-12
    assert s.p.reshape(-1)[s.cells[0]] == 0.0


def test_located_cells_and_cell_velocity_match_numpy():
    d = Domain((0, 0, 0), (0.3, 0.2, 0.1), (6, 4, 2))
    d.side("x-", "periodic")
    d.inlet("z-", (0, 0, 1.0)).side("z+", "outlet")
    s = FlowSolver(d)
    rng = np.random.default_rng(4)
    for q in s.q:
        q[...] = rng.standard_normal(q.shape)
    pts = rng.uniform(-0.05, 0.35, size=(400, 3))
    kind = np.ascontiguousarray(d.kind.reshape(-1))
    ref = d.cell_of(pts)
    for fluid_only in (False, True):
        got = np.empty(len(pts), dtype=np.int64)
        _locate(pts, d.lo, d.h, np.array(d.shape), np.array(d.g), d.dims[1], d.dims[2], kind, fluid_only, got)
        want = np.where(ref >= 0, np.where(kind[np.maximum(ref, 0)] == FLUID, ref, -1), -1) if fluid_only else ref
        assert np.array_equal(got, want)
    uc = np.empty((kind.size, 3))
    _cell_velocity(*(q.reshape(-1) for q in s.q), s.s, uc)
    inner = np.zeros(d.dims, dtype=bool)
    inner[d.inner] = True
    for a in range(3):
        want = 0.5 * (s.q[a] + np.roll(s.q[a], 1, axis=a))
        assert np.array_equal(uc[:, a].reshape(d.dims)[inner], want[inner])
