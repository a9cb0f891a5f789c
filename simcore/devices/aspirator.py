"""Aspirator channel: a vertical air channel fed from the side; the air rising through it
carries light impurities out of the top while the grain falls out of the bottom.

Frame (m): x from the feed wall (x = 0) to the back wall (x = ``depth``), y across
(|y| <= width/2), z up from the bottom opening (z = 0) to the top one (z = ``height``).
Four steel walls; the air rises uniformly at ``air_speed``. Particles: the rice grains
of the winnower source (MDPI, 2022), filled (1380 kg/m^3, the product) and unfilled
(100 kg/m^3, the impurity), volume-equivalent spheres of the 7.2 x 1.75 mm spheroid with
the Haider-Levenspiel drag at its sphericity and buoyancy, fed through a port on the feed
wall at ``feed_height`` moving in at ``feed_speed``, flown by the engine's Hertz-Mindlin
DEM with their contacts. A particle leaves at the top iff the air outruns its terminal
velocity: the carried-off share of one kind steps from 0 to 100 % at that air speed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from simcore.air import DragLaw, UniformAir
from simcore.devices import grain_shape
from simcore.devices.base import Device, DeviceParams, check_seed, figure, number
from simcore.factory import Factory, Feed
from simcore.sensors import Exit, Exits, ExitsResult
from simcore.simulation import Simulation
from simcore.walls import Plate

SPECIES = ("grain", "impurity")
MATERIAL = {"grain": "filled_grain", "impurity": "unfilled_grain"}
LENGTH, WIDTH = 7.2e-3, 1.75e-3   # rice grain, m (winnower source)


@dataclass(frozen=True)
class AspiratorParams(DeviceParams):
    """Aspirator parameters, SI (table in simcore/devices/README.md)."""

    device: ClassVar[str] = "aspirator"

    air_speed: float = number(4.0, "m/s", 0.0, 20.0, "upward air speed in the channel", plan="air_speed")
    depth: float = number(0.08, "m", 0.02, 0.5, "channel depth, feed wall to back wall", plan="depth_mm", scale=1e-3)
    width: float = number(0.05, "m", 0.01, 0.5, "channel width", plan="width_mm", scale=1e-3)
    height: float = number(0.4, "m", 0.05, 3.0, "channel height, bottom to top opening", plan="height_mm", scale=1e-3)
    feed_height: float = number(0.2, "m", 0.01, 3.0, "feed port centre above the bottom", plan="feed_height_mm",
                                scale=1e-3)
    feed_speed: float = number(0.2, "m/s", 0.0, 5.0, "speed of the fed particles into the channel",
                               plan="feed_speed")
    grain_rate: float = number(40.0, "1/s", 0.0, 1e4, "filled grains fed per second", plan="grain_rate")
    impurity_rate: float = number(20.0, "1/s", 0.0, 1e4, "unfilled grains fed per second", plan="impurity_rate")
    radius_sd: float = number(0.05, "-", 0.0, 0.3, "sd of the radius scale", plan="radius_sd")
    feed_time: float = number(0.5, "s", 0.01, 60.0, "feeding time", plan="feed_time")
    settle_time: float = number(2.0, "s", 0.0, 60.0, "run time after the feed stops", plan="settle_time")

    def check(self):
        if not 0.01 < self.feed_height < self.height - 0.01:
            raise self.error(f"feed_height {self.feed_height:g} m must lie inside the channel (0, {self.height:g}) m")
        if self.grain_rate + self.impurity_rate <= 0:
            raise self.error("needs a feed: grain_rate + impurity_rate > 0")


@dataclass(frozen=True)
class AspiratorResult:
    """removal: impurity mass out of the top / impurity fed, %; grain_loss: grain mass out
    of the top / grain fed, %; purity: grain mass / all mass out of the bottom, %;
    in_channel: particles still inside at the end; left: the sensor's record."""

    params: AspiratorParams
    seed: int
    removal: float
    grain_loss: float
    purity: float
    in_channel: int
    left: ExitsResult
    inside: np.ndarray

    def responses(self) -> dict[str, float]:
        return {"removal": self.removal, "grain_loss": self.grain_loss, "purity": self.purity,
                "in_channel": float(self.in_channel)}

    def to_dict(self) -> dict:
        return {"device": "aspirator", "seed": self.seed, "responses": self.responses()}

    def to_frame(self):
        return self.left.to_frame(SPECIES)


def run_aspirator(params=None, seed: int = 0) -> AspiratorResult:
    """Feed the channel for ``feed_time``, run ``settle_time`` more, count what left where.
    ``params``: AspiratorParams, plan names or None (defaults); ``seed`` fixes the feed."""
    p, seed = DEVICE.coerce(params), check_seed("aspirator", seed)
    d, w, h = p.depth, p.width, p.height
    sim = Simulation("seed003", seed=seed, domain=((-0.05, -w, -0.1), (d + 0.05, w, h + 0.1)), sample_interval=5e-3)
    for name in SPECIES:
        sim.add_species(name, MATERIAL[name])
    for x in (0.0, d):
        sim.add_wall(Plate((x, 0.0, h / 2), (0.0, w, 0.0), (0.0, 0.0, h)))
    for y in (-w / 2, w / 2):
        sim.add_wall(Plate((d / 2, y, h / 2), (d, 0.0, 0.0), (0.0, 0.0, h)))
    drag = DragLaw(cd_law="haider_levenspiel", sphericity=grain_shape.sphericity(LENGTH, WIDTH), buoyancy=True)
    sim.set_air(UniformAir(velocity=(0.0, 0.0, p.air_speed), drag=drag))
    r = grain_shape.equivalent_radius(LENGTH, WIDTH)
    feeds = tuple(Feed(name, rate, r, radius_sd=p.radius_sd, velocity=(p.feed_speed, 0.0, 0.0))
                  for name, rate in zip(SPECIES, (p.grain_rate, p.impurity_rate)) if rate > 0)
    port = (2.0 * r + 1e-3, 3.0 * r + 0.01)   # just off the feed wall, 1 cm deep
    sim.add_factory(Factory((port[0], -w / 2 + 1.5 * r, p.feed_height - 0.01),
                            (port[1], w / 2 - 1.5 * r, p.feed_height + 0.01), feeds, stop=p.feed_time))
    sensor = Exits([Exit("top", (0.0, 0.0, 1.0), h), Exit("bottom", (0.0, 0.0, -1.0), 0.0)])
    sim.add_sensor(sensor)
    sim.run(p.feed_time + p.settle_time)
    st, left = sim.state, sensor.result()
    fed = np.bincount(st.species[: st.n], weights=st.mass[: st.n], minlength=2)
    top = np.bincount(left.species[left.exit == 0], weights=left.mass[left.exit == 0], minlength=2)
    bottom = np.bincount(left.species[left.exit == 1], weights=left.mass[left.exit == 1], minlength=2)
    share = [float(100.0 * top[k] / fed[k]) if fed[k] > 0 else float("nan") for k in (0, 1)]
    inside = np.flatnonzero(st.active[: st.n])
    return AspiratorResult(p, seed, removal=share[1], grain_loss=share[0],
                           purity=float(100.0 * bottom[0] / bottom.sum()) if bottom.sum() > 0 else float("nan"),
                           in_channel=int(inside.size), left=left, inside=st.pos[inside].copy())


def _draw(res: AspiratorResult):
    """Side view: the channel, the feed port and where each particle left (top or bottom)."""
    p, left = res.params, res.left
    fig, ax = figure(figsize=(4, 6), dpi=110)
    for x in (0.0, p.depth * 1e3):
        ax.plot([x, x], [0, p.height * 1e3], "k-", lw=2)
    ax.plot([0], [p.feed_height * 1e3], "k>", ms=8, label="feed port")
    for k, colour in enumerate(("#c08020", "#d02020")):
        sel = left.species == k
        ax.scatter(left.pos[sel, 0] * 1e3, left.pos[sel, 2] * 1e3, s=8, c=colour,
                   label=f"{SPECIES[k]}: {int(np.sum(sel & (left.exit == 0)))} up, "
                         f"{int(np.sum(sel & (left.exit == 1)))} down")
    ax.annotate("air", (p.depth * 500, p.height * 900), (p.depth * 500, p.height * 600), ha="center",
                arrowprops={"arrowstyle": "->", "color": "#4080c0"})
    ax.set(xlabel="x / mm", ylabel="z / mm")
    ax.set_title(f"aspirator, air {p.air_speed:g} m/s: removal {res.removal:.0f} %", fontsize=9)
    ax.legend(loc="center right", fontsize=7)
    fig.tight_layout()
    return fig


DEVICE = Device(AspiratorParams, run_aspirator, draw=_draw, result_type=AspiratorResult)
PARAMETERS = DEVICE.parameters
simulate = DEVICE.simulate
render_png = DEVICE.render_png
