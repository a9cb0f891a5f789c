"""The OpenFOAM chamber case that simcore.fluid.peer writes (no OpenFOAM needed): the same
grid, inlet cells and inlet turbulence as our chamber, and the field-difference measures
on fields whose differences are known."""

import os
import re

import numpy as np
import pytest

from simcore.devices.winnower_chamber import Chamber
from simcore.fluid import peer


def _blocks(case):
    text = open(os.path.join(case, "system", "blockMeshDict")).read()
    return [tuple(int(v) for v in m) for m in re.findall(r"\((\d+) (\d+) 1\) simpleGrading", text)], text


@pytest.mark.parametrize("cell", [0.005, 0.01])
def test_chamber_case_has_our_grid_and_inlet_cells(tmp_path, cell):
    ch = Chamber(0.05, 7.0, cell=cell)
    d = ch.domain()
    case = str(tmp_path / "c")
    nx, rows, h = peer.chamber_case(case, ch)
    blocks, text = _blocks(case)
    assert [b[0] for b in blocks] == [d.shape[0]] * 3
    assert sum(b[1] for b in blocks) == d.shape[1]
    # the middle block is exactly the cells our domain marks as inlet on x-
    from simcore.fluid.grid import INLET
    col = np.flatnonzero(d.kind[d.g[0] - 1, d.inner[1], 0] == INLET)
    assert blocks[1][1] == col.size and blocks[0][1] == col[0]
    verts = [tuple(float(x) for x in v.split())
             for v in re.findall(r"\(([-0-9.e]+ [-0-9.e]+ [-0-9.e]+)\)", text.split("blocks")[0])]
    ys = sorted({v[1] for v in verts})
    assert ys[0] == pytest.approx(d.lo[1]) and ys[-1] == pytest.approx(d.hi[1])
    assert ys[1] == pytest.approx(d.lo[1] + col[0] * cell) and ys[2] - ys[1] == pytest.approx(col.size * cell)
    for patch in ("inlet", "backWall", "floor", "roof", "outlet", "frontAndBack"):
        assert re.search(rf"\b{patch}\s*{{", text)


def test_chamber_case_inlet_turbulence_is_our_k_epsilon_inlet(tmp_path):
    """k and epsilon at the inlet: the values our KEpsilon object sets on its inlet cells."""
    from simcore.fluid import FlowSolver

    ch = Chamber(0.05, 7.0, cell=0.01)
    case = str(tmp_path / "c")
    peer.chamber_case(case, ch)
    s = FlowSolver(ch.domain(), turbulence="k_epsilon")
    t = s.turbulence
    for name, ours in (("k", t.k_in_flat), ("epsilon", t.e_in_flat)):
        text = open(os.path.join(case, "0", name)).read()
        inlet = re.search(r"inlet\s*{\s*type fixedValue; value uniform ([0-9.e+-]+);", text)
        assert float(inlet.group(1)) == pytest.approx(float(ours.max()), rel=1e-5)
    u = open(os.path.join(case, "0", "U")).read()
    assert "uniform (7 0 0)" in u
    nut = open(os.path.join(case, "0", "nut")).read()
    assert nut.count("nutLowReWallFunction") == 3
    peer.chamber_case(str(tmp_path / "w"), ch, walls="wall_functions")
    assert open(str(tmp_path / "w" / "0" / "nut")).read().count("nutkWallFunction") == 3


def test_chamber_fields_measures_on_known_differences():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.5, 7.0, (40, 20, 2))
    same = peer.chamber_fields(a, a.copy(), 0.01, 0.05, 7.0)
    assert same["profile_rmse_over_U_mean"] == 0 and same["centreline_um_rel_rmse"] == 0
    b = a.copy()
    b[..., 0] += 0.7          # every u_x 0.7 m/s higher: profile RMSE 0.1 U at every station
    d = peer.chamber_fields(a, b, 0.01, 0.05, 7.0)
    for p in d["profiles"].values():
        assert p["rmse_over_U"] == pytest.approx(0.1)
    c = a * 1.1               # 10 % faster everywhere: peak u relative difference 1/1.1 - 1
    d = peer.chamber_fields(a, c, 0.01, 0.05, 7.0)
    assert d["centreline_um_rel_rmse"] == pytest.approx(1 - 1 / 1.1)
    assert d["centreline_peak_height_max_shift_m"] == 0


def test_peer_without_openfoam_says_so_and_bad_case_exits_2(monkeypatch, capsys):
    monkeypatch.setattr(peer.shutil, "which", lambda name: None)
    assert peer.main(["--case", "chamber"]) == 0
    assert "OpenFOAM is not installed" in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        peer.main(["--case", "chamber,foo"])
    assert e.value.code == 2
    assert "unknown case 'foo'" in capsys.readouterr().err
