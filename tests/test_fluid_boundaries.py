"""A fan with a fan curve blowing through a porous plate: the plate's pressure drop is
Idelchik's, and the fan settles where its curve meets that drop (an independent root)."""

import numpy as np
import pytest
from scipy.optimize import brentq

from simcore.errors import SimcoreInputError
from simcore.fluid import Domain, FlowSolver
from simcore.fluid.grid import idelchik_zeta

RHO = 1.205


def test_fan_curve_operating_point_through_a_perforated_plate():
    d = Domain((0, 0, 0), (0.6, 0.1, 0.05), (60, 4, 1))
    d.side("y-", "periodic")   # no side walls: a uniform stream
    area = 0.1 * 0.05
    flows, rises = [0.0, 4 * area, 8 * area], [200.0, 120.0, 0.0]
    d.fan("x-", list(zip(flows, rises))).side("x+", "outlet")
    d.add_porous_plate((0.3, 0.05, 0.025), (0, 0.1, 0), (0, 0, 0.05), open_area=0.4, thickness=0.002, hole=0.004)
    s = FlowSolver(d)
    s.steady(tol=1e-6, max_steps=50_000)
    zeta = idelchik_zeta(0.4, 0.002, 0.004)
    u_op = brentq(lambda u: np.interp(u * area, flows, rises) - zeta * 0.5 * RHO * u * u, 0.1, 7.9)
    u_fan = float(d.cell_vel[d.fans[0]["mask"]][:, 0].mean())
    assert u_fan == pytest.approx(u_op, rel=1e-4)
    p = s.pressure()[:, 0, 0]
    assert p[25] - p[34] == pytest.approx(zeta * 0.5 * RHO * u_fan ** 2, rel=1e-5)
    assert -s.flux("x-") == pytest.approx(u_fan * area, rel=1e-9)


def test_idelchik_thin_plate_value():
    """Thin sharp-edged plate (l/d = 0, tau = 1.35), f = 0.5: (0.5 * 0.5^0.75 + 1.35 *
    0.5^1.375 + 0.25) / 0.25 = 4.32 (Idelchik diagram 8-3 formula evaluated by hand)."""
    f = 0.5
    by_hand = (0.5 * (1 - f) ** 0.75 + 1.35 * (1 - f) ** 1.375 + (1 - f) ** 2) / f ** 2
    assert idelchik_zeta(0.5, 0.0, 0.004) == pytest.approx(by_hand)
    assert 4.2 < by_hand < 4.4


def test_fan_curve_must_fall():
    d = Domain((0, 0, 0), (0.6, 0.1, 0.05), (60, 4, 1))
    with pytest.raises(SimcoreInputError, match="flow rising and pressure falling"):
        d.fan("x-", [(0.0, 10.0), (1.0, 20.0)])


def test_a_sieve_plate_among_the_walls_becomes_its_porous_layer():
    """add_walls turns a SievePlate into the porous plate of its hole fraction (it called
    the open_area_fraction property, a TypeError). Square 4 mm holes at 10 mm pitch on a
    100 x 50 mm plate: 9 x 5 fit, open area 45 x 16 mm^2 / 5000 mm^2 = 0.144 (by hand)."""
    from simcore.walls import SievePlate

    def domain():
        return Domain((0, 0, 0), (0.6, 0.1, 0.05), (60, 4, 1))

    sieve = SievePlate((0.3, 0.05, 0.025), (0, 0.1, 0), (0, 0, 0.05), aperture="square", aperture_size=0.004,
                       pitch=0.01)
    by_walls = domain().add_walls([sieve])
    by_hand = domain().add_porous_plate((0.3, 0.05, 0.025), (0, 0.1, 0), (0, 0, 0.05), open_area=0.144,
                                        thickness=0.01, hole=0.004)
    assert by_walls.log[-1]["porous"][3] == pytest.approx(0.144, rel=1e-12)
    assert np.count_nonzero(by_walls.porous_res) > 0
    assert np.allclose(by_walls.porous_res, by_hand.porous_res, rtol=1e-12, atol=0)
    assert np.array_equal(by_walls.porous_axis, by_hand.porous_axis)
