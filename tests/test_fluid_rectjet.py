"""Turbulent rectangular jet of aspect ratio 3 (3-D k-epsilon, coarse: 48 x 20 x 20 cells,
about 20 s CPU): momentum flux carried on from the slot, K S of a self-similar Gaussian
round jet, and the jet turning round (b_z / b_y -> 1) as the axisymmetric-type region of
low-aspect-ratio rectangular jets begins (simcore/fluid/verify_rectjet.py names the
sources; the far-field constants are checked in the full case, python -m simcore.verify)."""

from simcore.fluid import verify_rectjet as R


def test_rectangular_jet_coarse():
    import numba

    # one thread: on the loaded 2-core CI machine threads only add CPU time (the parallel
    # kernels give the serial result bitwise)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        cases = R.rect_jet_cases(quick=True)
    finally:
        numba.set_num_threads(threads)
    bad = [c for c in cases if not c.passed]
    assert not bad, "\n".join(f"{c.case}: expected {c.expected:g}, measured {c.measured:g}" for c in bad)


def test_far_field_fit_recovers_a_known_round_jet():
    """The fit itself, on a synthetic round jet with K = 5.8, x0 = 2 De, S = 0.094."""
    import numpy as np

    de = 1.95
    xs = np.arange(1.0, 60.0)
    r = {"x_over_B": xs, "De_over_B": de, "um": 5.8 * de / (xs - 2 * de),
         "by": 0.094 * (xs - 1.0), "bz": 0.094 * (xs - 1.0) + 0.3}
    f = R.far_field(r, 30.0, 55.0)
    assert abs(f["K"] - 5.8) < 1e-9 and abs(f["x0_over_De"] - 2.0) < 1e-9
    assert abs(f["S_y"] - 0.094) < 1e-12 and abs(f["S_z"] - 0.094) < 1e-12
    assert abs(f["core_over_De"] - 7.8) < 1e-9
