"""Bad input to the air solver gives one clear SimcoreInputError; the cache reuses a
field only for identical inputs; VTK and PNG output."""

import json
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from simcore.errors import SimcoreInputError
from simcore.fluid import Domain, FlowSolver
from simcore.fluid.cache import steady_field
from simcore.fluid.coupling import Coupling
from simcore.fluid.io import write_png, write_vtr


def _cavity(n=12, re=100.0):
    d = Domain((0, 0, 0), (1, 1, 1), (n, n, 1), rho=1.0, mu=1.0 / re)
    d.side("y+", "wall", (1.0, 0.0, 0.0))
    return d


def _duct(u=2.0):
    d = Domain((0, 0, 0), (0.4, 0.1, 0.1), (16, 8, 1), rho=1.0, mu=0.01)
    d.inlet("x-", (u, 0, 0), lo=(0, 0.025, 0), hi=(0, 0.075, 0.1)).side("x+", "outlet")
    return d


def test_inlet_outside_the_grid():
    d = Domain((0, 0, 0), (0.4, 0.1, 0.1), (16, 8, 1))
    with pytest.raises(SimcoreInputError, match=r"inlet on side 'x-': y range -0.05..0.05 m is not inside"):
        d.inlet("x-", (1, 0, 0), lo=(0, -0.05, 0), hi=(0, 0.05, 0.1))


def test_slot_narrower_than_two_cells():
    d = Domain((0, 0, 0), (0.4, 0.1, 0.1), (16, 8, 1))
    with pytest.raises(SimcoreInputError, match=r"spans 1 cell\(s\) of 0.0125 m; it needs at least 2"):
        d.inlet("x-", (1, 0, 0), lo=(0, 0.05, 0), hi=(0, 0.0624, 0.1))


def test_inlet_without_outlet_and_unknown_names():
    d = Domain((0, 0, 0), (0.4, 0.1, 0.1), (16, 8, 1))
    d.inlet("x-", (1, 0, 0))
    with pytest.raises(SimcoreInputError, match="inlet but no outlet"):
        FlowSolver(d)
    with pytest.raises(SimcoreInputError, match="side 'w-' is not one of"):
        d.side("w-", "wall")
    with pytest.raises(SimcoreInputError, match="turbulence model 'les' is unknown"):
        FlowSolver(_duct(), turbulence="les")


def test_cfl_and_diffusion_limits():
    s = FlowSolver(_cavity())
    with pytest.raises(SimcoreInputError, match=r"breaks the CFL limit: Courant number .* use dt <="):
        s.advance(1.0, dt=0.5)
    s = FlowSolver(_cavity(re=0.01))
    with pytest.raises(SimcoreInputError, match=r"breaks the diffusion limit"):
        s.advance(0.01, dt=1e-2)


@pytest.mark.parametrize("method", ["march", "local"])
def test_divergence_names_time_step_and_cell(method):
    # cfl 30: diffusion number 15 on a viscous cavity (the Courant number is capped by the
    # donor-cell weight, so a fast cavity no longer blows up)
    s = FlowSolver(_cavity(n=16, re=1.0))
    with pytest.raises(SimcoreInputError, match=r"diverged at t = [0-9.e+-]+ s, step \d+: .* at cell \(\d+, \d+, 0\)"):
        s.steady(cfl=30.0, max_steps=2000, method=method)


def test_no_convergence_in_budget():
    with pytest.raises(SimcoreInputError, match=r"did not converge in 30 steps: residual .* > 1e-08"):
        FlowSolver(_cavity()).steady(tol=1e-8, max_steps=30)


def test_coupling_bad_names():
    from simcore.simulation import Simulation

    sim = Simulation("seed003")
    with pytest.raises(SimcoreInputError, match="drag closure 'stokes' is unknown"):
        Coupling(FlowSolver(_cavity()), sim, drag="stokes")
    with pytest.raises(SimcoreInputError, match="coupling interval 0 must be >= 1"):
        Coupling(FlowSolver(_cavity()), sim, interval=0)


def test_cache_reuses_only_identical_inputs(tmp_path):
    opts = dict(tol=1e-4, max_steps=5000)
    s1, hit1 = steady_field(_duct(), cache_dir=tmp_path, **opts)
    s2, hit2 = steady_field(_duct(), cache_dir=tmp_path, **opts)
    assert (hit1, hit2) == (False, True)
    assert np.array_equal(s1.q[0], s2.q[0]) and np.array_equal(s1.p, s2.p)
    s3, hit3 = steady_field(_duct(u=3.0), cache_dir=tmp_path, **opts)
    assert not hit3 and s3.q[0].max() > 1.4 * s1.q[0].max()
    # a stored key that does not match its file name (edited, or a hash collision) recomputes
    js = [p for p in os.listdir(tmp_path) if p.endswith(".json")]
    assert len(js) == 2 and not [p for p in os.listdir(tmp_path) if p.endswith(".part")]
    for name in js:
        path = tmp_path / name
        data = json.loads(path.read_text())
        data["key"]["domain"]["mu"] = 1.0
        path.write_text(json.dumps(data))
    _, hit4 = steady_field(_duct(), cache_dir=tmp_path, **opts)
    assert not hit4


def test_cache_recomputes_fields_of_an_older_solver(tmp_path, monkeypatch):
    import simcore.fluid.cache as cache

    opts = dict(tol=1e-4, max_steps=5000)
    monkeypatch.setattr(cache, "SOLVER_VERSION", cache.SOLVER_VERSION - 1)   # the solver before
    old, hit_old = steady_field(_duct(), cache_dir=tmp_path, **opts)
    monkeypatch.undo()
    assert not hit_old and len(list(tmp_path.glob("*.json"))) == 1
    new_key = cache.key_of(_duct(), None, dict(sorted(opts.items())))
    assert new_key["solver"] == cache.SOLVER_VERSION
    # the old field, even when stored under the current key's name, is not reused
    old_hash = next(tmp_path.glob("*.json")).stem
    for suffix in (".json", ".npz"):
        os.replace(tmp_path / (old_hash + suffix), tmp_path / (cache.digest(new_key) + suffix))
    s = FlowSolver(_duct())
    assert not cache.load(s, os.fspath(tmp_path), new_key)
    s1, hit1 = steady_field(_duct(), cache_dir=tmp_path, **opts)
    s2, hit2 = steady_field(_duct(), cache_dir=tmp_path, **opts)
    assert (hit1, hit2) == (False, True) and s1.steps > 0 and np.array_equal(s1.q[0], s2.q[0])


def test_vtr_and_png(tmp_path):
    s = FlowSolver(_cavity())
    s.steady(tol=1e-4)
    path = write_vtr(s, tmp_path / "air.vtr")
    root = ET.parse(path).getroot()
    arrays = {a.get("Name"): a for a in root.iter("DataArray")}
    vel = np.array(arrays["velocity"].text.split(), dtype=float).reshape(-1, 3)
    assert vel.shape == (12 * 12, 3)
    # VTK orders x fastest: cell (i=3, j=10) is row 10 * 12 + 3
    assert vel[10 * 12 + 3] == pytest.approx(s.cell_velocity()[3, 10, 0])
    assert len(arrays["x"].text.split()) == 13
    png = write_png(s, tmp_path / "air.png", title="cavity")
    assert open(png, "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(SimcoreInputError, match="output folder .* does not exist"):
        write_vtr(s, tmp_path / "missing" / "air.vtr")
    assert not (tmp_path / "missing").exists()
