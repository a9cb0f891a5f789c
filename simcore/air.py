"""Prescribed air fields and the aerodynamic drag on a sphere (one-way coupling).

Every field has ``kernel_args() -> (code, params, grid_meta, grid_uvw)``; the engine
calls :func:`air_drag` per active particle and step with those four arrays (contract:
docs/simcore_interfaces.md). Code 0 is "no air".

Drag force (seed 003_ca625a8f385a6e5b.txt, eq. 9, written with the usual 1/2)::

    P = 1/2 C_d rho_air A |u - v| (u - v) * drag_factor,   A = pi r^2

with ``u`` the local air velocity, ``v`` the particle's, ``r`` the radius of the
volume-equivalent sphere and ``drag_factor`` a per-particle multiplier of C_d A (1 for a
sphere; the device models use it for shape and orientation scatter).

``params`` layout (float64), shared by all fields::

    [0] rho_air  kg/m^3        [1] mu_air  Pa s
    [2] cd_law   (CD_FIXED, CD_SCHILLER_NAUMANN, CD_MORSI_ALEXANDER, CD_HAIDER_LEVENSPIEL)
    [3] cd_fixed (used by CD_FIXED)
    [4] buoyancy flag (1: add -rho_air V g)
    [5:8] gravity vector m/s^2 (for buoyancy)
    [8] sphericity (Haider-Levenspiel only, 0 < phi <= 1)
    [9] offset of the turbulence block in params (0: no turbulence)
    [10:] field block (see each class), then the turbulence block.

Turbulence block: ``[intensity, n_modes, 10 numbers per mode (k_x, k_y, k_z, omega,
a_x, a_y, a_z, b_x, b_y, b_z)]``: a kinematic-simulation field (random Fourier modes,
Kraichnan 1970, Phys. Fluids 13:22) u' = I |U| sum_n a_n cos(k_n.x + w_n t) +
b_n sin(k_n.x + w_n t), with a_n, b_n normal to k_n (divergence-free) and scaled so each
component has unit mean square over the ensemble. It gives the spatially and
temporally correlated gusts of a turbulent jet without a CFD solve.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from simcore.errors import SimcoreInputError

AIR_NONE = 0
AIR_UNIFORM = 1
AIR_JET = 2
AIR_GRID = 3

CD_FIXED = 0
CD_SCHILLER_NAUMANN = 1
CD_MORSI_ALEXANDER = 2
CD_HAIDER_LEVENSPIEL = 3

CD_LAWS = {
    "fixed": CD_FIXED,
    "schiller_naumann": CD_SCHILLER_NAUMANN,
    "morsi_alexander": CD_MORSI_ALEXANDER,
    "haider_levenspiel": CD_HAIDER_LEVENSPIEL,
}

HEADER = 10
MODE_WIDTH = 10

# Rajaratnam, "Turbulent Jets" (Elsevier, 1976), ch. 2, plane jet from a slot of width
# 2 b0: u_m/U0 = 3.50 (x/b0)^-1/2 and half-velocity width b = 0.10 x, profile
# u/u_m = exp(-0.693 (y/b)^2). Per full slot width B = 2 b0: 3.50/sqrt(2) = 2.475.
PLANE_JET_DECAY = 3.50 / math.sqrt(2.0)
PLANE_JET_SPREAD = 0.10
LN2 = math.log(2.0)


# --------------------------------------------------------------------------- drag laws
@njit(cache=True)
def drag_coefficient(law, reynolds, cd_fixed, sphericity):
    """C_d of a sphere (or volume-equivalent sphere) at particle Reynolds number Re.

    - CD_FIXED: ``cd_fixed``.
    - CD_SCHILLER_NAUMANN (Schiller & Naumann 1933): 24/Re (1 + 0.15 Re^0.687) for
      Re < 1000, 0.44 above.
    - CD_MORSI_ALEXANDER (Morsi & Alexander 1972, J. Fluid Mech. 55:193): a1 + a2/Re +
      a3/Re^2, eight Re ranges.
    - CD_HAIDER_LEVENSPIEL (Haider & Levenspiel 1989, Powder Technol. 58:63, eq. 10):
      24/Re (1 + A Re^B) + C/(1 + D/Re) with A..D functions of the sphericity phi; Re and
      the area are those of the volume-equivalent sphere. For non-spherical grains.
    """
    if law == CD_FIXED:
        return cd_fixed
    re = reynolds
    if re < 1e-12:
        re = 1e-12
    if law == CD_SCHILLER_NAUMANN:
        if re < 1000.0:
            return 24.0 / re * (1.0 + 0.15 * re ** 0.687)
        return 0.44
    if law == CD_MORSI_ALEXANDER:
        if re < 0.1:
            a1, a2, a3 = 0.0, 24.0, 0.0
        elif re < 1.0:
            a1, a2, a3 = 3.690, 22.73, 0.0903
        elif re < 10.0:
            a1, a2, a3 = 1.222, 29.1667, -3.8889
        elif re < 100.0:
            a1, a2, a3 = 0.6167, 46.50, -116.67
        elif re < 1000.0:
            a1, a2, a3 = 0.3644, 98.33, -2778.0
        elif re < 5000.0:
            a1, a2, a3 = 0.357, 148.62, -47500.0
        elif re < 10000.0:
            a1, a2, a3 = 0.46, -490.546, 578700.0
        else:
            a1, a2, a3 = 0.5191, -1662.5, 5416700.0
        return a1 + a2 / re + a3 / (re * re)
    # Haider-Levenspiel
    p = sphericity
    a = math.exp(2.3288 - 6.4581 * p + 2.4486 * p * p)
    b = 0.0964 + 0.5565 * p
    c = math.exp(4.905 - 13.8944 * p + 18.4222 * p * p - 10.2599 * p * p * p)
    d = math.exp(1.4681 + 12.2584 * p - 20.7322 * p * p + 15.8855 * p * p * p)
    return 24.0 / re * (1.0 + a * re ** b) + c / (1.0 + d / re)


# --------------------------------------------------------------------------- fields
@njit(cache=True)
def _plane_jet_factor(x, s, slot):
    """u/U0 across one slot dimension of width ``slot`` at axial distance x (m).

    Potential core of length x_c = 2.475^2 B (where the decay law reaches 1), shrinking
    linearly; a Gaussian shear layer of half-width 0.1 x outside it; beyond x_c the
    developed plane jet of Rajaratnam (1976). Continuous at x_c.
    """
    if x <= 0.0:
        return 1.0 if abs(s) <= 0.5 * slot else 0.0
    xc = PLANE_JET_DECAY * PLANE_JET_DECAY * slot
    b = PLANE_JET_SPREAD * x
    if x < xc:
        yc = 0.5 * slot * (1.0 - x / xc)
        d = abs(s) - yc
        if d <= 0.0:
            return 1.0
        return math.exp(-LN2 * (d / b) ** 2)
    um = PLANE_JET_DECAY * math.sqrt(slot / x)
    return um * math.exp(-LN2 * (s / b) ** 2)


@njit(cache=True)
def _trilinear(grid_meta, grid_uvw, x, y, z):
    nx = int(grid_meta[0])
    ny = int(grid_meta[1])
    nz = int(grid_meta[2])
    fx = (x - grid_meta[3]) / grid_meta[6]
    fy = (y - grid_meta[4]) / grid_meta[7]
    fz = (z - grid_meta[5]) / grid_meta[8]
    # Still air outside the field's box (a CFD domain knows nothing beyond itself).
    eps = 1e-9
    if fx < -eps or fy < -eps or fz < -eps:
        return 0.0, 0.0, 0.0
    if fx > nx - 1 + eps or fy > ny - 1 + eps or fz > nz - 1 + eps:
        return 0.0, 0.0, 0.0
    i = min(max(int(math.floor(fx)), 0), max(nx - 2, 0))
    j = min(max(int(math.floor(fy)), 0), max(ny - 2, 0))
    k = min(max(int(math.floor(fz)), 0), max(nz - 2, 0))
    tx = min(max(fx - i, 0.0), 1.0) if nx > 1 else 0.0
    ty = min(max(fy - j, 0.0), 1.0) if ny > 1 else 0.0
    tz = min(max(fz - k, 0.0), 1.0) if nz > 1 else 0.0
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    for di in range(2):
        wi = tx if di == 1 else 1.0 - tx
        ii = min(i + di, nx - 1)
        for dj in range(2):
            wj = ty if dj == 1 else 1.0 - ty
            jj = min(j + dj, ny - 1)
            for dk in range(2):
                wk = tz if dk == 1 else 1.0 - tz
                kk = min(k + dk, nz - 1)
                w = wi * wj * wk
                if w == 0.0:
                    continue
                base = ((ii * ny + jj) * nz + kk) * 3
                out0 += w * grid_uvw[base]
                out1 += w * grid_uvw[base + 1]
                out2 += w * grid_uvw[base + 2]
    return out0, out1, out2


@njit(cache=True)
def air_velocity(code, params, grid_meta, grid_uvw, x, y, z, t):
    """Air velocity (m/s) at point (x, y, z) (m) and time t (s)."""
    u = 0.0
    v = 0.0
    w = 0.0
    if code == AIR_UNIFORM:
        u = params[HEADER]
        v = params[HEADER + 1]
        w = params[HEADER + 2]
    elif code == AIR_JET:
        p = HEADER
        u0 = params[p]
        ox, oy, oz = params[p + 1], params[p + 2], params[p + 3]
        ax, ay, az = params[p + 4], params[p + 5], params[p + 6]
        hx, hy, hz = params[p + 7], params[p + 8], params[p + 9]
        wx, wy, wz = params[p + 10], params[p + 11], params[p + 12]
        slot_h = params[p + 13]
        slot_w = params[p + 14]
        rx, ry, rz = x - ox, y - oy, z - oz
        xa = rx * ax + ry * ay + rz * az
        if xa < 0.0:
            return 0.0, 0.0, 0.0
        sh = rx * hx + ry * hy + rz * hz
        sw = rx * wx + ry * wy + rz * wz
        s = u0 * _plane_jet_factor(xa, sh, slot_h) * _plane_jet_factor(xa, sw, slot_w)
        u = s * ax
        v = s * ay
        w = s * az
    elif code == AIR_GRID:
        u, v, w = _trilinear(grid_meta, grid_uvw, x, y, z)
    else:
        return 0.0, 0.0, 0.0
    toff = int(params[9])
    if toff > 0:
        inten = params[toff]
        nm = int(params[toff + 1])
        speed = math.sqrt(u * u + v * v + w * w)
        if inten > 0.0 and speed > 0.0:
            du = 0.0
            dv = 0.0
            dw = 0.0
            for n in range(nm):
                q = toff + 2 + n * MODE_WIDTH
                ph = params[q] * x + params[q + 1] * y + params[q + 2] * z + params[q + 3] * t
                c = math.cos(ph)
                sn = math.sin(ph)
                du += params[q + 4] * c + params[q + 7] * sn
                dv += params[q + 5] * c + params[q + 8] * sn
                dw += params[q + 6] * c + params[q + 9] * sn
            amp = inten * speed
            u += amp * du
            v += amp * dv
            w += amp * dw
    return u, v, w


@njit(cache=True)
def buoyancy(params, volume):
    """-rho_air V g (N) when the field has buoyancy on, else zero; V in m^3."""
    if params[4] == 0.0:
        return 0.0, 0.0, 0.0
    rho = params[0]
    return -rho * volume * params[5], -rho * volume * params[6], -rho * volume * params[7]


@njit(cache=True)
def relative_cd(params, rel, r_ref):
    """C_d of the field's drag law at Re = rho |u - v| 2 r_ref / mu (r_ref in m)."""
    re = params[0] * rel * 2.0 * r_ref / params[1]
    return drag_coefficient(int(params[2]), re, params[3], params[8])


@njit(cache=True, inline="always")
def relative_air(code, params, grid_meta, grid_uvw, x, y, z, vx, vy, vz, t):
    """Air velocity relative to a body at (x, y, z) m moving at (vx, vy, vz) m/s, time t s:
    (u - v components, |u - v|) in m/s."""
    u, v, w = air_velocity(code, params, grid_meta, grid_uvw, x, y, z, t)
    rux = u - vx
    ruy = v - vy
    ruz = w - vz
    return rux, ruy, ruz, math.sqrt(rux * rux + ruy * ruy + ruz * ruz)


@njit(cache=True)
def air_drag(code, params, grid_meta, grid_uvw, x, y, z, vx, vy, vz, radius, drag_factor, t):
    """Drag (+ optional buoyancy) force (N) on a sphere of radius ``radius`` (m) at
    (x, y, z) moving at (vx, vy, vz) (m/s) at time t (s). Seed 003 eq. 9."""
    if code == AIR_NONE:
        return 0.0, 0.0, 0.0
    fx, fy, fz = buoyancy(params, 4.0 / 3.0 * math.pi * radius ** 3)
    rux, ruy, ruz, rel = relative_air(code, params, grid_meta, grid_uvw, x, y, z, vx, vy, vz, t)
    if rel == 0.0:
        return fx, fy, fz
    cd = relative_cd(params, rel, radius)
    k = 0.5 * cd * params[0] * math.pi * radius * radius * rel * drag_factor
    return fx + k * rux, fy + k * ruy, fz + k * ruz


# --------------------------------------------------------------------------- classes
def _unit(vec, name):
    a = np.asarray(vec, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise SimcoreInputError(f"{name} must be 3 finite numbers, got {vec!r}")
    n = float(np.linalg.norm(a))
    if n == 0.0:
        raise SimcoreInputError(f"{name} must be a non-zero vector, got {vec!r}")
    return a / n


def _positive(value, name, unit):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SimcoreInputError(f"{name} must be a number ({unit}), got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise SimcoreInputError(f"{name} must be > 0 {unit}, got {value!r}")
    return v


@dataclass(frozen=True)
class DragLaw:
    """Air properties and the C_d law shared by every field.

    rho_air: air density, kg/m^3 (> 0; 1.205 at 20 C). mu_air: dynamic viscosity, Pa s
    (> 0; 1.81e-5 at 20 C). cd_law: one of ``CD_LAWS``. cd_fixed: C_d for ``"fixed"``.
    sphericity: Wadell sphericity in (0, 1] for ``"haider_levenspiel"``.
    buoyancy: add the weight of displaced air. gravity: m/s^2, for buoyancy.
    """

    rho_air: float = 1.205
    mu_air: float = 1.81e-5
    cd_law: str = "schiller_naumann"
    cd_fixed: float = 0.44
    sphericity: float = 1.0
    buoyancy: bool = False
    gravity: tuple = (0.0, 0.0, -9.81)

    def __post_init__(self):
        _positive(self.rho_air, "rho_air", "kg/m^3")
        _positive(self.mu_air, "mu_air", "Pa s")
        if self.cd_law not in CD_LAWS:
            raise SimcoreInputError(
                f"unknown drag law {self.cd_law!r}; choose one of {sorted(CD_LAWS)}")
        _positive(self.cd_fixed, "cd_fixed", "(dimensionless)")
        if not (0.0 < float(self.sphericity) <= 1.0):
            raise SimcoreInputError(
                f"sphericity must be in (0, 1], got {self.sphericity!r}")
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise SimcoreInputError(f"gravity must be 3 finite numbers, got {self.gravity!r}")

    def header(self) -> np.ndarray:
        g = np.asarray(self.gravity, dtype=float)
        return np.array([self.rho_air, self.mu_air, CD_LAWS[self.cd_law], self.cd_fixed,
                         1.0 if self.buoyancy else 0.0, g[0], g[1], g[2],
                         self.sphericity, 0.0])

    def cd(self, reynolds: float) -> float:
        """C_d at particle Reynolds number ``reynolds`` (Python-side helper)."""
        return float(drag_coefficient(CD_LAWS[self.cd_law], float(reynolds),
                                      float(self.cd_fixed), float(self.sphericity)))


@dataclass(frozen=True)
class Turbulence:
    """Synthetic jet turbulence: ``intensity`` = rms fluctuation per component / local
    mean speed (0.05-0.2 in free jets); ``length_scale`` m (about the slot width);
    ``n_modes`` Fourier modes; ``seed`` fixes the modes (record it with the run)."""

    intensity: float = 0.1
    length_scale: float = 0.02
    n_modes: int = 16
    seed: int = 0

    def __post_init__(self):
        if not (0.0 <= float(self.intensity) < 1.0):
            raise SimcoreInputError(
                f"turbulence intensity must be in [0, 1), got {self.intensity!r}")
        _positive(self.length_scale, "turbulence length_scale", "m")
        if int(self.n_modes) < 1 or int(self.n_modes) > 256:
            raise SimcoreInputError(f"n_modes must be 1..256, got {self.n_modes!r}")

    def block(self, mean_speed: float) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        n = int(self.n_modes)
        out = np.zeros(2 + n * MODE_WIDTH)
        out[0] = self.intensity
        out[1] = n
        amps = np.zeros((n, 6))
        for m in range(n):
            kdir = rng.normal(size=3)
            kdir /= np.linalg.norm(kdir)
            # wavenumbers spread over a decade around 2 pi / L
            kmag = 2.0 * math.pi / self.length_scale * math.exp(rng.uniform(-1.0, 1.0))
            k = kmag * kdir
            # an eddy of wavenumber k turns over at about k u' = k I U
            omega = kmag * max(mean_speed, 1e-9) * rng.uniform(0.5, 1.5) * self.intensity
            a = np.cross(rng.normal(size=3), kdir)
            b = np.cross(rng.normal(size=3), kdir)
            out[2 + m * MODE_WIDTH: 2 + (m + 1) * MODE_WIDTH] = [*k, omega, *a, *b]
            amps[m] = [*a, *b]
        # E[u'^2 per component] = sum(|a|^2 + |b|^2) / 2 / 3 -> scale to 1
        ms = float(np.sum(amps ** 2)) / 2.0 / 3.0
        scale = 1.0 / math.sqrt(ms)
        for m in range(n):
            q = 2 + m * MODE_WIDTH
            out[q + 4:q + 10] *= scale
        return out


def _assemble(drag: DragLaw, block: np.ndarray, turb: Turbulence | None, speed: float):
    params = np.concatenate([drag.header(), np.asarray(block, dtype=float)])
    if turb is not None and turb.intensity > 0.0:
        params[9] = len(params)
        params = np.concatenate([params, turb.block(speed)])
    return params


class _Field:
    code = AIR_NONE

    def kernel_args(self):
        raise NotImplementedError

    def velocity_at(self, points, t: float = 0.0) -> np.ndarray:
        """Air velocity (m/s) at ``points`` (M, 3) m, time t s -> (M, 3)."""
        code, params, meta, uvw = self.kernel_args()
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        out = np.empty_like(pts)
        for i, (x, y, z) in enumerate(pts):
            out[i] = air_velocity(code, params, meta, uvw, x, y, z, float(t))
        return out

    def force_on(self, pos, vel, radius, drag_factor=1.0, t=0.0) -> np.ndarray:
        """Drag (+buoyancy) force (N) on one sphere; a Python-side convenience."""
        code, params, meta, uvw = self.kernel_args()
        x, y, z = (float(c) for c in pos)
        vx, vy, vz = (float(c) for c in vel)
        return np.array(air_drag(code, params, meta, uvw, x, y, z, vx, vy, vz, float(radius),
                                 float(drag_factor), float(t)))


_EMPTY = np.zeros(1)


class NoAir(_Field):
    """Still air and no drag at all (code 0)."""

    def kernel_args(self):
        return AIR_NONE, np.zeros(HEADER), np.zeros(9), _EMPTY


@dataclass(frozen=True)
class UniformAir(_Field):
    """A uniform air velocity ``velocity`` (m/s) everywhere, e.g. a fall test in still
    air (velocity 0) or flow through a sieve."""

    velocity: tuple = (0.0, 0.0, 0.0)
    drag: DragLaw = field(default_factory=DragLaw)
    turbulence: Turbulence | None = None

    code = AIR_UNIFORM

    def __post_init__(self):
        v = np.asarray(self.velocity, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise SimcoreInputError(f"air velocity must be 3 finite numbers (m/s), got "
                                    f"{self.velocity!r}")

    def kernel_args(self):
        v = np.asarray(self.velocity, dtype=float)
        return (AIR_UNIFORM, _assemble(self.drag, v, self.turbulence,
                                       float(np.linalg.norm(v))), np.zeros(9), _EMPTY)


@dataclass(frozen=True)
class RectangularJet(_Field):
    """Free jet from a rectangular outlet of ``slot_h`` x ``slot_w`` (m) centred at
    ``origin`` (m), blowing along ``axis`` at ``exit_speed`` U0 (m/s, >= 0).

    ``height_dir`` (normal to ``axis``) carries ``slot_h``; the third direction is
    axis x height_dir and carries ``slot_w``. Model: the product of two plane jets
    (one per slot dimension), each with a potential core, a Gaussian shear layer
    b = 0.1 x and the developed decay u_m/U0 = 2.475 (B/x)^1/2 (Rajaratnam 1976,
    ch. 2). The product reproduces the three regions Rajaratnam (1976, ch. 13)
    describes for rectangular jets: potential core (x < 6.1 B_small), characteristic
    decay ~ x^-1/2 (up to 6.1 B_large), axisymmetric decay ~ sqrt(B_h B_w)/x.
    Behind the outlet plane (axial coordinate < 0) the air is still.
    """

    exit_speed: float = 7.0
    slot_h: float = 0.05
    slot_w: float = 0.15
    origin: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (1.0, 0.0, 0.0)
    height_dir: tuple = (0.0, 0.0, 1.0)
    drag: DragLaw = field(default_factory=DragLaw)
    turbulence: Turbulence | None = None

    code = AIR_JET

    def __post_init__(self):
        try:
            u0 = float(self.exit_speed)
        except (TypeError, ValueError):
            raise SimcoreInputError(
                f"jet exit_speed must be a number (m/s), got {self.exit_speed!r}") from None
        if not math.isfinite(u0) or u0 < 0.0:
            raise SimcoreInputError(
                f"jet exit_speed must be >= 0 m/s, got {self.exit_speed!r}")
        _positive(self.slot_h, "jet slot_h", "m")
        _positive(self.slot_w, "jet slot_w", "m")
        o = np.asarray(self.origin, dtype=float)
        if o.shape != (3,) or not np.all(np.isfinite(o)):
            raise SimcoreInputError(f"jet origin must be 3 finite numbers (m), got "
                                    f"{self.origin!r}")
        a = _unit(self.axis, "jet axis")
        h = _unit(self.height_dir, "jet height_dir")
        if abs(float(a @ h)) > 1e-6:
            raise SimcoreInputError(
                f"jet height_dir {self.height_dir!r} must be normal to axis {self.axis!r}")

    def kernel_args(self):
        a = _unit(self.axis, "jet axis")
        h = _unit(self.height_dir, "jet height_dir")
        w = np.cross(a, h)
        block = np.concatenate([[self.exit_speed], np.asarray(self.origin, float), a, h, w,
                                [self.slot_h, self.slot_w]])
        return (AIR_JET, _assemble(self.drag, block, self.turbulence, self.exit_speed),
                np.zeros(9), _EMPTY)

    def centreline_speed(self, x: float) -> float:
        """Centre-line speed (m/s) at axial distance x (m) from the outlet."""
        return float(self.exit_speed * _plane_jet_factor(x, 0.0, self.slot_h)
                     * _plane_jet_factor(x, 0.0, self.slot_w))


@dataclass(frozen=True, eq=False)
class GriddedAir(_Field):
    """Air velocity on a regular grid, trilinearly interpolated; still air outside.

    ``origin`` (m) is the grid's lowest corner, ``spacing`` (m) per axis, ``uvw``
    an array (nx, ny, nz, 3) m/s. Build it from a CFD export with :meth:`from_csv`.
    """

    origin: tuple
    spacing: tuple
    uvw: np.ndarray
    drag: DragLaw = field(default_factory=DragLaw)
    turbulence: Turbulence | None = None

    code = AIR_GRID

    def __post_init__(self):
        u = np.asarray(self.uvw, dtype=float)
        if u.ndim != 4 or u.shape[3] != 3:
            raise SimcoreInputError(f"grid uvw must have shape (nx, ny, nz, 3), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise SimcoreInputError("grid uvw contains NaN or infinite velocities")
        for s in self.spacing:
            _positive(s, "grid spacing", "m")

    @classmethod
    def from_csv(cls, path, drag: DragLaw | None = None, turbulence=None,
                 scale: float = 1.0) -> GriddedAir:
        """Read a CSV with header ``x,y,z,u,v,w`` (m, m/s; extra columns ignored; any
        row order), whose points form a complete regular grid. ``scale`` multiplies
        coordinates (e.g. 0.001 for mm)."""
        path = os.fspath(path)
        try:
            fh = open(path, newline="", encoding="utf-8")
        except OSError as exc:
            raise SimcoreInputError(f"cannot read air field {path}: {exc.strerror}") from None
        with fh:
            reader = csv.reader(fh)
            try:
                header = [h.strip().lower() for h in next(reader)]
            except StopIteration:
                raise SimcoreInputError(f"{path}: empty file; expected header x,y,z,u,v,w") from None
            need = ["x", "y", "z", "u", "v", "w"]
            missing = [c for c in need if c not in header]
            if missing:
                raise SimcoreInputError(
                    f"{path}, line 1: missing column(s) {missing}; header must hold "
                    f"x,y,z,u,v,w (got {header})")
            cols = [header.index(c) for c in need]
            rows = []
            for lineno, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                vals = []
                for c, name in zip(cols, need):
                    cell = row[c].strip() if c < len(row) else ""
                    try:
                        val = float(cell)
                    except ValueError:
                        raise SimcoreInputError(
                            f"{path}, line {lineno}, column {name}: {cell!r} is not a "
                            f"number") from None
                    if not math.isfinite(val):
                        raise SimcoreInputError(
                            f"{path}, line {lineno}, column {name}: {cell!r} is not finite")
                    vals.append(val)
                rows.append(vals)
        if not rows:
            raise SimcoreInputError(f"{path}: no data rows after the header")
        data = np.array(rows)
        data[:, :3] *= scale
        axes: list[np.ndarray] = []
        for d, name in enumerate("xyz"):
            levels = np.unique(np.round(data[:, d], 12))
            if len(levels) > 1:
                steps = np.diff(levels)
                if np.max(steps) - np.min(steps) > 1e-6 * np.max(steps):
                    raise SimcoreInputError(
                        f"{path}: {name} values are not evenly spaced (steps from "
                        f"{np.min(steps):g} to {np.max(steps):g}); resample to a regular grid")
            axes.append(levels)
        shape = tuple(len(a) for a in axes)
        if int(np.prod(shape)) != len(data):
            raise SimcoreInputError(
                f"{path}: {len(data)} rows do not fill the {shape[0]}x{shape[1]}x{shape[2]} "
                f"grid spanned by the x, y, z values (missing or duplicate points)")
        spacing = [float(a[1] - a[0]) if len(a) > 1 else 1.0 for a in axes]
        idx = [np.rint((data[:, d] - axes[d][0]) / spacing[d]).astype(int) for d in range(3)]
        uvw = np.full(shape + (3,), np.nan)
        uvw[idx[0], idx[1], idx[2]] = data[:, 3:6]
        if np.isnan(uvw).any():
            raise SimcoreInputError(f"{path}: duplicate grid points; each (x, y, z) once")
        return cls(origin=tuple(float(a[0]) for a in axes), spacing=tuple(spacing),
                   uvw=uvw, drag=drag or DragLaw(), turbulence=turbulence)

    def kernel_args(self):
        u = np.ascontiguousarray(self.uvw, dtype=float)
        nx, ny, nz, _ = u.shape
        meta = np.array([nx, ny, nz, *map(float, self.origin), *map(float, self.spacing)])
        speed = float(np.max(np.linalg.norm(u, axis=3))) if u.size else 0.0
        return AIR_GRID, _assemble(self.drag, np.zeros(0), self.turbulence, speed), meta, \
            u.reshape(-1)
