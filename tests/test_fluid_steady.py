"""The steady solve with local pseudo-time steps (simcore.fluid.steady) against the global
march of FlowSolver.steady: both solve the same discrete steady equations, so their
converged fields must agree to the convergence tolerance, and the local one must be a
fixed point of the march. Cases: the lid-driven cavity at Re 100 and 1000 (also against
Ghia, Ghia and Shin 1982), the k-epsilon plane jet and the winnower chamber (k-epsilon
with wall functions, a jet that attaches to the collection plane)."""

import numpy as np
import pytest

from simcore.errors import SimcoreInputError
from simcore.fluid import Domain, FlowSolver
from simcore.fluid import verify as V


def _cavity(re, n):
    d = Domain((0, 0, 0), (1, 1, 1), (n, n, 1), rho=1.0, mu=1.0 / re)
    d.side("y+", "wall", (1.0, 0.0, 0.0))
    return FlowSolver(d)


def _jet():
    B = 0.02
    d = Domain((0, -4 * B, 0), (12 * B, 4 * B, B), (48, 32, 1))
    d.inlet("x-", (10.0, 0, 0), lo=(0, -B / 2, 0), hi=(0, B / 2, B))
    d.side("x+", "outlet").side("y-", "outlet").side("y+", "outlet")
    return FlowSolver(d, turbulence="k_epsilon")


def _chamber():
    from simcore.devices.winnower_chamber import Chamber

    return FlowSolver(Chamber(0.05, 7.0, cell=0.01).domain(), turbulence="k_epsilon")


def _max_diff(a, b):
    return max(float(np.abs(a.q[i] - b.q[i]).max()) for i in range(3)) / a.u_ref


@pytest.mark.parametrize("make, tol, limit", [
    (lambda: _cavity(100, 32), 1e-6, 1e-5),     # measured 1e-7
    (lambda: _cavity(1000, 48), 1e-5, 1e-4),
    (_jet, 1e-3, 2e-2),                         # measured 1.2e-2 (the march: 1.6e-2 from a tol 1e-5 field)
    (_chamber, 2e-5, 2e-4),                     # measured 3.1e-5
], ids=["cavity100", "cavity1000", "plane_jet", "chamber"])
def test_local_steps_converge_to_the_march_field(make, tol, limit):
    march, local = make(), make()
    rm = march.steady(tol=tol, max_steps=100_000, method="march")
    rl = local.steady(tol=tol, max_steps=100_000, method="local")
    assert rl.converged and rl.residual < tol
    assert rl.max_divergence < 1e-12
    assert _max_diff(march, local) < limit
    # the local field is a steady state of the march: it does not move from there
    before = [q.copy() for q in local.q]
    local.steady(tol=tol, max_steps=100_000, min_steps=40, method="march")
    assert max(float(np.abs(local.q[i] - before[i]).max()) for i in range(3)) / local.u_ref < limit
    if march.turbulence is None:
        assert rl.steps < rm.steps


def test_local_is_the_default_method():
    a, b = _cavity(100, 16), _cavity(100, 16)
    ra = a.steady(tol=1e-5)
    rb = b.steady(tol=1e-5, method="local")
    assert ra.steps == rb.steps and all(np.array_equal(a.q[i], b.q[i]) for i in range(3))


@pytest.mark.parametrize("method", ["march", "local"])
def test_steady_field_does_not_depend_on_the_step(method):
    # the donor-cell weight is fixed (kernels.UPWIND), so a smaller pseudo-time step
    # (cfl 0.5 -> 0.15) gives the same steady field to the tolerance (measured 9e-10 U
    # march, 3e-8 local); with the old weight (1.1 x the Courant number) the two fields
    # differed by 6.4e-2 U here, by either method
    a, b = _cavity(1000, 16), _cavity(1000, 16)
    a.steady(tol=1e-7, max_steps=200_000, cfl=0.5, method=method)
    b.steady(tol=1e-7, max_steps=200_000, cfl=0.15, method=method)
    assert _max_diff(a, b) < 1e-5


def test_bad_upwind_weight():
    d = Domain((0, 0, 0), (1, 1, 1), (8, 8, 1))
    for bad in (0.0, 1.5, "0.3", float("nan")):
        with pytest.raises(SimcoreInputError, match="upwind"):
            FlowSolver(d, upwind=bad)


def test_local_cavity_re1000_against_ghia():
    s = _cavity(1000, 48)
    s.steady(tol=1e-5, max_steps=100_000, method="local")
    yg, xg = np.array(V.GHIA_Y), np.array(V.GHIA_X)
    u = s.velocity_at(np.c_[np.full(yg.size, 0.5), yg, np.full(yg.size, 0.5)])[:, 0]
    v = s.velocity_at(np.c_[xg, np.full(xg.size, 0.5), np.full(xg.size, 0.5)])[:, 1]
    # the quick verification case's tolerance for this grid (u 0.117, v 0.114 by the march)
    assert np.abs(u - np.array(V.GHIA_U[1000])).max() < 0.2
    assert np.abs(v - np.array(V.GHIA_V[1000])).max() < 0.2


def test_bad_steady_options():
    s = _cavity(100, 8)
    with pytest.raises(SimcoreInputError, match="method 'simple' is unknown"):
        s.steady(method="simple")
    from simcore.fluid.steady import local_steady

    with pytest.raises(SimcoreInputError, match="max_ratio"):
        local_steady(s, max_ratio=0.5)
    with pytest.raises(SimcoreInputError, match="did not converge in 60 steps"):
        s.steady(tol=1e-12, max_steps=60, method="local")
