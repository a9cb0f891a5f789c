"""Desirability against the worked example of Myers & Montgomery (1995) as reproduced in
the vignette of R's desirability package (Kuhn, "The desirability Package", sec. 4-5):
conversion (max, A = 80, B = 97) and thermal activity (target 55 : 57.5 : 60) from two
fitted quadratics in time, temperature and catalyst (coded; axial distance 1.682).

Published: at the centre, conversion 81.09 (d = 0.06411765), activity 59.85 (d = 0.06),
overall D = 0.06202466. Maximising D in the cube |x_i| <= 1.682 (Nelder-Mead, many
starts): D = 0.9425 at (-0.5117, 1.682, -0.5864), conversion 95.1, activity 57.5; in the
sphere of radius 1.682: D = 0.8582 at (-0.5095, 1.5034, -0.5561), conversion 92.52.
"""

import numpy as np
import pytest

from doe.coding import Factor
from doe.errors import UserError
from doe.fit import Surface
from doe.optimize.desirability import Goal, overall_desirability, parse_goal
from doe.optimize.feasible import feasible_grid
from doe.optimize.region import make_region
from doe.optimize.search import optimize
from doe.terms import model_terms

FACTORS = [Factor("time", -1, 1), Factor("temperature", -1, 1), Factor("catalyst", -1, 1)]


def conversion(x):
    x1, x2, x3 = np.atleast_2d(x).T
    return (81.09 + 1.0284 * x1 + 4.043 * x2 + 6.2037 * x3 - 1.8366 * x1 ** 2 + 2.9382 * x2 ** 2
            - 5.1915 * x3 ** 2 + 2.215 * x1 * x2 + 11.375 * x1 * x3 - 3.875 * x2 * x3)


def activity(x):
    x1, x2, x3 = np.atleast_2d(x).T
    return (59.85 + 3.583 * x1 + 0.2546 * x2 + 2.2298 * x3 + 0.83479 * x1 ** 2 + 0.07484 * x2 ** 2
            + 0.05716 * x3 ** 2 - 0.3875 * x1 * x2 - 0.375 * x1 * x3 + 0.3125 * x2 * x3)


def surface(fn, name):
    """The published equation as a doe.fit.Surface: coefficients recovered by exact
    least squares on 30 random points of the polynomial (no hand transcription of the term order)."""
    terms = model_terms("quadratic", 3)
    pts = np.random.default_rng(0).uniform(-1, 1, (30, 3))
    from doe.terms import model_matrix

    coef = np.linalg.lstsq(model_matrix(pts, terms), fn(pts), rcond=None)[0]
    return Surface(tuple(FACTORS), name, tuple(terms), coef, np.eye(len(coef)) * 1e-4, 1.0, 10)


MODELS = {"conversion": surface(conversion, "conversion"), "activity": surface(activity, "activity")}
GOALS = [parse_goal("conversion:max:80:97"), parse_goal("activity:target:55:57.5:60")]


def test_centre_desirabilities_match_vignette():
    y = [float(conversion(np.zeros(3))[0]), float(activity(np.zeros(3))[0])]
    d = [float(GOALS[0].desirability(y[0])), float(GOALS[1].desirability(y[1]))]
    assert d == pytest.approx([0.06411765, 0.06], abs=1e-8)
    assert overall_desirability(np.array([d]), [3, 3])[0] == pytest.approx(0.06202466, abs=1e-8)


@pytest.mark.parametrize("kind, D_pub, x_pub, conv_pub", [
    ("cube", 0.9425094, [-0.5117132, 1.682, -0.5863863], 95.1),
    ("sphere", 0.8581525, [-0.5094851, 1.5034146, -0.5561415], 92.52),
])
def test_optimum_matches_vignette(kind, D_pub, x_pub, conv_pub):
    axial = 1.682 * np.vstack([np.eye(3), -np.eye(3)])
    region = make_region(FACTORS, kind, coded_runs=axial, radius=1.682 if kind == "sphere" else None)
    res = optimize(MODELS, GOALS, region, n_random=30, seed=1)
    best = res.best
    # a gradient optimiser may do slightly better than the published Nelder-Mead, never worse
    assert best.desirability >= D_pub - 1e-4
    assert best.desirability == pytest.approx(D_pub, abs=2e-3)
    x = np.array([best.coded[f.name] for f in FACTORS])
    assert np.allclose(x, x_pub, atol=0.03)
    assert best.responses["conversion"]["pred"] == pytest.approx(conv_pub, abs=0.1)
    assert best.responses["activity"]["pred"] == pytest.approx(57.5, abs=0.02)


def test_importance_and_weight_formulas():
    # Design-Expert: D = (prod d_i^r_i)^(1/sum r_i); weight is the exponent of d
    assert overall_desirability(np.array([[0.5, 0.8]]), [5, 1])[0] == pytest.approx((0.5 ** 5 * 0.8) ** (1 / 6))
    assert overall_desirability(np.array([[0.5, 0.0]]), [5, 1])[0] == 0.0
    g = Goal("y", "max", 0, 10, weight=2)
    assert g.desirability(5) == pytest.approx(0.25)
    g = Goal("y", "min", 0, 10, weight=0.5)
    assert g.desirability(7.5) == pytest.approx(0.5)
    t = Goal("y", "target", 0, 10, target=4)
    assert t.desirability([0, 2, 4, 7, 10, 11]) == pytest.approx([0, 0.5, 1, 0.5, 0, 0])
    r = parse_goal("y:range:1:2")
    assert list(r.desirability([0.5, 1.5, 2.5])) == [0, 1, 0]


def test_bad_goal_specs():
    with pytest.raises(UserError, match="outside its limits"):
        parse_goal("activity:target:55:61:60")
    with pytest.raises(UserError, match="importance"):
        parse_goal("loss:min:0:5:importance=7")
    with pytest.raises(UserError, match="unknown goal"):
        parse_goal("loss:lowest")
    with pytest.raises(UserError, match="LOW"):
        parse_goal("loss:min:5:1")
    with pytest.raises(UserError, match="not a number"):
        parse_goal("loss:min:a:5")


def test_a_goal_without_limits_says_so():
    # found by mypy: shortfall, progress and feasible did arithmetic on the None limits of a
    # goal not yet filled from the data (TypeError) where desirability gave a clear error
    g = Goal("loss", "min")
    for method in (g.desirability, g.shortfall, g.progress, g.feasible):
        with pytest.raises(UserError, match="goal on loss: limits not set"):
            method([1.0, 2.0])
    filled = g.with_default_limits(1.0, 3.0)
    assert list(filled.feasible([0.5, 3.5])) == [True, False]
    assert list(filled.progress([1.0, 2.0])) == [1.0, 0.5]


def test_feasible_grid_against_direct_evaluation():
    axial = 1.682 * np.vstack([np.eye(3), -np.eye(3)])
    region = make_region(FACTORS, "cube", coded_runs=axial)
    grid = feasible_grid(MODELS, GOALS, region, "time", "catalyst", held_coded={"temperature": 1.0}, n=21)
    g = np.linspace(-1.682, 1.682, 21)
    T, C = np.meshgrid(g, g)
    pts = np.column_stack([T.ravel(), np.ones(T.size), C.ravel()])
    ok = (conversion(pts) >= 80) & (activity(pts) >= 55) & (activity(pts) <= 60)
    assert np.array_equal(grid.feasible.ravel(), ok)
    assert 0 < grid.feasible_fraction < 1
    assert np.allclose(grid.responses["activity"].ravel(), activity(pts), atol=1e-8)
