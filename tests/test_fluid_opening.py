"""The opening boundary (Domain.opening: total pressure 0, OpenFOAM's totalPressure with
pressureInletOutletVelocity) against Bernoulli and against the plain outlet."""

import numpy as np
import pytest

from simcore.errors import SimcoreInputError
from simcore.fluid import Domain, FlowSolver


def _periodic_channel(nx=20):
    # periodic across: a uniform flow along x, no wall and so no shear (no viscous loss)
    d = Domain((0, 0, 0), (0.01 * nx, 0.1, 0.01), (nx, 10, 1))
    d.side("y-", "periodic")
    d.side("y+", "periodic")
    return d


def test_air_drawn_from_rest_has_static_pressure_minus_half_u_squared():
    # still room air drawn in at a fixed speed U: Bernoulli from rest, p = -U^2 / 2 (kinematic)
    # in the whole uniform stream, where a static p = 0 outlet would give p = 0
    U = 2.0
    d = _periodic_channel()
    d.opening("x-")
    d.inlet("x+", (U, 0.0, 0.0))        # a fixed outflow (the speed points out of the box)
    s = FlowSolver(d)
    s.steady(tol=1e-8)
    assert np.allclose(s.cell_velocity()[..., 0], U, rtol=1e-9)
    assert np.allclose(s.pressure() / d.rho, -0.5 * U * U, rtol=1e-9)
    assert s.flux("x-") == pytest.approx(-s.flux("x+"), rel=1e-12)


def test_pressure_driven_inflow_is_bernoulli_speed():
    # a body force b along a channel from an opening to a static p = 0 outlet: the pressure
    # rises by b L_eff along the uniform stream, so p = -u^2/2 at the opening gives
    # u = sqrt(2 b L_eff). The two Dirichlet values sit at the centres of the boundary
    # cells, half a cell outside each end: L_eff = L + h (the force acts on nx + 1 faces)
    b, nx = 50.0, 20
    d = _periodic_channel(nx)
    d.opening("x-")
    d.outlet("x+")
    s = FlowSolver(d, body=(b, 0.0, 0.0))
    s.steady(tol=1e-8, max_steps=20000)
    u = s.cell_velocity()[..., 0]
    l_eff = (nx + 1) * d.h[0]
    assert np.allclose(u, np.sqrt(2.0 * b * l_eff), rtol=1e-6)
    assert u.mean() == pytest.approx(np.sqrt(2.0 * b * 0.2), rel=0.03)


def test_opening_with_only_outflow_is_the_outlet():
    # a jet leaving through the far end: every face there flows out, so the opening holds
    # static p = 0, and the field is the plain outlet's
    fields = []
    for kind in ("outlet", "opening"):
        d = Domain((0, 0, 0), (0.3, 0.1, 0.01), (30, 10, 1), mu=1e-3)    # Re 48: a steady laminar jet
        d.inlet("x-", (1.0, 0.0, 0.0), lo=(0, 0.03, 0), hi=(0, 0.07, 0.01))
        getattr(d, kind)("x+")
        s = FlowSolver(d)
        s.steady(tol=1e-6, max_steps=20000)
        fields.append((s.cell_velocity(), s.pressure(), s))
    (u0, p0, _), (u1, p1, s1) = fields
    assert np.all(s1.openings.inflow == False)  # noqa: E712
    assert np.all(s1.p.reshape(-1)[s1.openings.cells] == 0.0)
    assert np.allclose(u1, u0, atol=1e-12) and np.allclose(p1, p0, atol=1e-12)


def test_suction_through_a_slot_mass_balance_and_total_pressure_k_epsilon():
    # a fixed outflow across the far end draws room air in through a slot of the back
    # wall: the slot carries the whole flow, and each of its cells holds p = -u_n^2 / 2 of
    # its face (the lagged value, to the steady tolerance)
    U = 1.0
    d = Domain((0, 0, 0), (0.3, 0.1, 0.01), (30, 10, 1))
    d.inlet("x+", (U, 0.0, 0.0))
    d.opening("x-", lo=(0, 0.03, 0), hi=(0, 0.07, 0.01))
    s = FlowSolver(d, turbulence="k_epsilon")
    s.steady(tol=1e-5, max_steps=40000)
    assert s.flux("x-") == pytest.approx(-s.flux("x+"), rel=1e-9)
    op = s.openings
    un = s.q[0].reshape(-1)[op.face]          # the x- side: inward = +u
    assert np.all(op.inflow) and np.all(un > 2.0 * U)   # 4 of 10 cells carry it all
    assert np.allclose(s.p.reshape(-1)[op.cells], -0.5 * un ** 2, rtol=1e-4)
    # the room's air brings the ambient k in
    assert np.allclose(s.turbulence.k.reshape(-1)[op.cells], s.turbulence.k_amb)


def test_opening_input_errors():
    d = _periodic_channel()
    with pytest.raises(SimcoreInputError, match="periodic"):
        d.opening("y+")
    d = Domain((0, 0, 0), (0.2, 0.1, 0.01), (20, 10, 1))
    with pytest.raises(SimcoreInputError, match="opening on side 'x-'"):
        d.opening("x-", lo=(0, 0.2, 0), hi=(0, 0.3, 0.01))


def test_cached_fan_field_comes_back_at_its_operating_speed(tmp_path):
    # a fan's speed is a boundary, not a stored array: read back from the cache it must be
    # where the solve left it (the curve's flow at the stored pressure), not the start speed
    from simcore.fluid import steady_field

    def domain():
        d = Domain((0, 0, 0), (0.6, 0.1, 0.05), (60, 4, 1))
        d.side("y-", "periodic")
        area = 0.1 * 0.05
        d.fan("x-", [(0.0, 200.0), (4 * area, 120.0), (8 * area, 0.0)]).side("x+", "outlet")
        d.add_porous_plate((0.3, 0.05, 0.025), (0, 0.1, 0), (0, 0, 0.05), open_area=0.4, thickness=0.002,
                           hole=0.004)
        return d

    solved, cached = steady_field(domain(), cache_dir=tmp_path, tol=1e-6, max_steps=50_000)
    again, cached2 = steady_field(domain(), cache_dir=tmp_path, tol=1e-6, max_steps=50_000)
    assert not cached and cached2
    start = domain().cell_vel[domain().fans[0]["mask"]][:, 0].mean()
    u0 = solved.domain.cell_vel[solved.domain.fans[0]["mask"]][:, 0].mean()
    u1 = again.domain.cell_vel[again.domain.fans[0]["mask"]][:, 0].mean()
    assert abs(u0 - start) > 0.1 * u0            # the solve moved the fan
    assert u1 == pytest.approx(u0, rel=1e-3)
    assert again.flux("x-") == pytest.approx(solved.flux("x-"), rel=1e-3)
