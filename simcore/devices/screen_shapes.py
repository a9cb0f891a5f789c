"""The screen's particles as bonded spheres (rigid clumps), after the source's Figure 2.

Source 002 ("Analysis of threshed rice mixture separation through vibration screen
using discrete element method") builds its grains, shriveled grains
and short stalks with the bonded particle method, "multiple spheres adhered together",
each sphere of the particle's material. Its Figure 2 is not in the text; what is used
here is the simplest shape with the sizes it gives: a straight chain of equal spheres
whose union spans the particle's length and width (7.2 x 2.0 mm grain, 7.2 x 1.5 mm
shriveled grain, 20 x 4.5 mm stalk), consecutive spheres at most 1.6 radii apart so the
waist between two spheres keeps at least 0.6 of the width (no notch for a neighbour to
lock into). The mass is the union's volume times the material density (the source's
particles weigh what their spheres do); the union is larger than the ellipsoid of the
same length and width (see :func:`volume_ratio_to_spheroid`).
"""

from __future__ import annotations

import math

import numpy as np

from simcore.clumps import ClumpTemplate, make_template
from simcore.errors import SimcoreInputError

MAX_SPACING = 1.6  # centre spacing / sphere radius: the waist keeps sqrt(1 - 0.8^2) = 0.6 of the width


def chain(name: str, length: float, width: float) -> ClumpTemplate:
    """A straight chain of equal spheres of radius width/2 spanning ``length`` end to end."""
    if not (length > 0 and width > 0) or width > length:
        raise SimcoreInputError(f"{name}: length {length!r} m and width {width!r} m must be > 0, "
                                "width <= length")
    r = 0.5 * width
    span = length - width
    n = max(1, int(math.ceil(span / (MAX_SPACING * r) - 1e-9)) + 1) if span > 0 else 1
    x = np.linspace(-0.5 * span, 0.5 * span, n)
    centres = np.column_stack([x, np.zeros(n), np.zeros(n)])
    return make_template(name, centres, np.full(n, r), resolution=120)


def flat_chain(name: str, length: float, width: float, thickness: float) -> ClumpTemplate:
    """A flat grain: two parallel chains of spheres of diameter ``thickness``, side by side
    so that the union is ``width`` wide, ``thickness`` thick and ``length`` long (a paddy
    grain is longer than wide and wider than thick). thickness == width is :func:`chain`."""
    if not (0 < thickness <= width <= length):
        raise SimcoreInputError(f"{name}: need 0 < thickness {thickness!r} <= width {width!r} <= length "
                                f"{length!r} (m)")
    if thickness == width:
        return chain(name, length, width)
    r = 0.5 * thickness
    span = length - thickness
    n = max(1, int(math.ceil(span / (MAX_SPACING * r) - 1e-9)) + 1) if span > 0 else 1
    x = np.linspace(-0.5 * span, 0.5 * span, n)
    off = 0.5 * (width - thickness)
    centres = np.vstack([np.column_stack([x, np.full(n, side * off), np.zeros(n)]) for side in (-1.0, 1.0)])
    return make_template(name, centres, np.full(2 * n, r), resolution=120)


def volume_ratio_to_spheroid(t: ClumpTemplate, length: float, width: float) -> float:
    """The clump's volume over that of the prolate spheroid of the same length and width."""
    return t.volume / (math.pi / 6.0 * length * width * width)


__all__ = ["chain", "flat_chain", "volume_ratio_to_spheroid", "MAX_SPACING"]
