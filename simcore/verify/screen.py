"""Verification group "screen": the vibrating screen of source 002 ("Analysis of threshed
rice mixture separation through vibration screen using discrete element method") on
the louvre chaffer with clump particles, the grids too long for the test suite.

Checks (``cases``), each against a computation that is not the screen's own output:

- The grains and shriveled grains on the louvre ride with the sieve: their mean speed is
  the sieve's mean speed, (2 / pi) A omega = 4 A f for the drive A sin(2 pi f t), within
  15 %, at source 002's Table 3 amplitudes (20-35 mm) and frequencies (3-6 Hz), seeds
  1-3 (quick preset). This is why the speed rises with A f and not with the inclination
  (simcore/devices/README.md, screen section).
- No short stalk passes the louvre (the stalk is thicker than the slot), over all those
  runs.
- One charge of the source's mixture at the base case (0.25 s of its feed on a 0.1 m
  strip, run for 2 s, by when the sieve has cleared; the rig's test, source 002 section
  3.2, weighs everything that passed): every grain fed has passed, and the passed mass
  falls from sample box 1 to box 5 (seeds 1-3). Source 002's other claim, that no box
  holds more than half, is not reproduced (box 1 holds about 90 %; the candidates'
  measured effects are in the README), so it is not a case here.

``quick``: seed 1 at 3 and 6 Hz (speed and stalks) and one charge.
"""

from __future__ import annotations

from typing import Any

from simcore.verify.base import Case, bound_case, relative_case

SPEED_TOL = 0.15
TABLE3 = ([{"amplitude": a * 1e-3} for a in (20.0, 25.0, 30.0, 35.0)]
          + [{"frequency": f} for f in (3.0, 5.0, 6.0)])
CHARGE: dict[str, Any] = {"preset": "strip", "feed_time": 0.25, "duration": 2.0}


def sieve_mean_speed(amplitude: float, frequency: float) -> float:
    """Mean |velocity| (m/s) of a point moving A sin(2 pi f t): (2 / pi) 2 pi f A."""
    return 4.0 * amplitude * frequency


def _quick_run(kw: dict, seed: int):
    from simcore.devices.screen import ScreenParams, run_screen

    return run_screen(ScreenParams(preset="quick", stalk_rate=40.0, **kw), seed=seed)


def speed_cases(settings, seeds) -> list[Case]:
    out = []
    stalks_fed = stalks_passed = 0
    for kw in settings:
        for seed in seeds:
            res = _quick_run(kw, seed)
            p = res.params
            theory = sieve_mean_speed(p.amplitude, p.frequency)
            for sp in ("grain", "shriveled"):
                out.append(relative_case(f"screen: mean speed {sp}, A {p.amplitude * 1e3:g} mm, f {p.frequency:g} Hz,"
                                         f" seed {seed} (4 A f, m/s)", theory, res.mean_speed[sp], SPEED_TOL))
            stalks_fed += res.fed["stalk"]
            stalks_passed += res.stalks_passed
    out.append(bound_case(f"screen: short stalks passed of {stalks_fed} fed", 0.0, float(stalks_passed),
                          float(stalks_passed), 0.0))
    return out


def charge_cases(seeds, extra: dict | None = None) -> list[Case]:
    from simcore.devices.screen import ScreenParams, run_screen

    out = []
    for seed in seeds:
        res = run_screen(ScreenParams(**CHARGE, **(extra or {})), seed=seed)
        share = res.box_share
        rises = max(b - a for a, b in zip(share, share[1:]))
        out.append(bound_case(f"screen: charge, box shares fall front to back, seed {seed} (largest rise, %)",
                              0.0, rises, max(rises, 0.0), 0.0))
        out.append(bound_case(f"screen: charge, grains passed by {CHARGE['duration']:g} s, seed {seed} (%)", 100.0,
                              res.sieving_rate, (100.0 - res.sieving_rate) / 100.0, 0.05))
    return out


def cases(quick: bool = False) -> list[Case]:
    if quick:
        return speed_cases([{"frequency": 3.0}, {"frequency": 6.0}], (1,)) + charge_cases((1,))
    return speed_cases(TABLE3, (1, 2, 3)) + charge_cases((1, 2, 3))


__all__ = ["cases", "charge_cases", "sieve_mean_speed", "speed_cases"]
