"""The device protocol (simcore.devices.base): one declaration gives validation, the plan
mapping and the README's parameter tables; every declared device keeps the contract of
experiments/devices.py."""

from dataclasses import dataclass
from typing import ClassVar

import pytest

from simcore.devices import docs
from simcore.devices.base import Device, DeviceParams, choice, number, parameter_table
from simcore.errors import SimcoreInputError


@dataclass(frozen=True)
class Jet(DeviceParams):
    device: ClassVar[str] = "jet"
    width: float = number(0.05, "m", 0.005, 0.2, "outlet height", plan="width_mm", scale=1e-3)
    speed: float = number(7.0, "m/s", 0.0, 30.0, "exit speed", plan="air_speed")
    dt: float = number(5e-4, "s", 1e-6, 5e-3, "step")
    preset: str = choice("full", ("full", "quick"), "scale", plan="preset")


def test_plan_names_map_to_si_and_bad_values_name_the_plan_unit():
    assert Jet.from_plan({"width_mm": 80, "preset": "quick"}) == Jet(width=0.08, preset="quick")
    assert Jet.plan_names() == {"width_mm": ("width", 1e-3), "air_speed": ("speed", 1.0), "preset": ("preset", None)}
    for plan, match in [({"width_mm": 500}, r"jet width_mm = 500.0 mm is outside its range \[5, 200\] mm"),
                        ({"dt": 1}, "jet has no parameter 'dt'; known: air_speed, preset, width_mm"),
                        ({"air_speed": "fast"}, "'air_speed' must be a number, got 'fast'"),
                        ({"air_speed": True}, "must be a number"),
                        ({"preset": "slow"}, "preset must be 'full' or 'quick', got 'slow'")]:
        with pytest.raises(SimcoreInputError, match=match):
            Jet.from_plan(plan)
    with pytest.raises(SimcoreInputError, match=r"jet dt = 1.0 s is outside its range \[1e-06, 0.005\] s"):
        Jet(dt=1.0)
    with pytest.raises(SimcoreInputError, match="jet speed must be a number"):
        Jet(speed=float("nan"))


@dataclass(frozen=True)
class Fan(DeviceParams):
    device: ClassVar[str] = "fan"
    speed: float = number(7.0, "m/s", 0.0, 30.0, "exit speed", plan="air_speed")


def test_a_device_takes_its_own_params_plan_names_or_none_and_refuses_another_devices():
    dev = Device(Jet, lambda p, seed: None)
    assert dev.coerce(None) == Jet() and dev.coerce(Jet(speed=3.0)) == Jet(speed=3.0)
    assert dev.coerce({"air_speed": 3.0}) == Jet(speed=3.0)
    # another device's params were read as plan names (AttributeError: no .items())
    with pytest.raises(SimcoreInputError, match="jet takes Jet or plan names, got Fan"):
        dev.coerce(Fan())


def test_table_rows_in_plan_units_and_api_fields_in_si():
    table = parameter_table(Jet)
    assert "| `width_mm` | outlet height | mm | 50 | 5 to 200 | - |" in table
    assert "| `dt` | step | s | 0.0005 | 1e-06 to 0.005 | - |" in table


def test_readme_tables_equal_the_declarations():
    with open(docs.README, encoding="utf-8") as fh:
        text = fh.read()
    found = docs.devices()
    assert {"winnower", "shoe", "aspirator"} <= set(found)
    for name, dev in found.items():
        block = docs.block_pattern(name).search(text)
        if name in ("winnower", "shoe", "aspirator"):
            assert block, f"README has no parameter table for {name}"
        if block:
            assert block.group(0) == parameter_table(dev.params), \
                f"README table of {name} is stale: run python -m simcore.devices.docs --write"


def test_every_declared_device_keeps_the_study_contract():
    for name, dev in docs.devices().items():
        module = __import__(dev.run.__module__, fromlist=["x"])
        assert module.PARAMETERS == dev.params.plan_names(), name
        assert callable(module.simulate) and set(module.simulate.parameters) == set(module.PARAMETERS), name
        assert callable(module.render_png), name
        with pytest.raises(SimcoreInputError, match="no parameter 'not_a_parameter'"):
            module.simulate({"not_a_parameter": 1}, seed=0)
